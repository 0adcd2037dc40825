// sanrld built with SANRL_WEB=OFF: no bundle, so `/` says how to get the dashboard.
#include "server/web_embedded.hpp"

namespace sanrl::server::web_embedded {

std::span<const File> all() {
  static const File files[] = {
      {"index.html",
       "<!doctype html><html lang=en><meta charset=utf-8><title>sanrld</title><link rel=icon href=\"data:,\">"
       "<p>This sanrld was built without its dashboard (<code>-DSANRL_WEB=OFF</code>). Build it with Node.js "
       "and npm present (<code>docker/install-deps.sh</code>) to serve the dashboard here. The API is under "
       "<a href=\"/v1/health\">/v1</a>; it is described in <code>api/openapi.yaml</code>.</p>\n"},
  };
  return files;
}

}  // namespace sanrl::server::web_embedded
