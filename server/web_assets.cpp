#include "server/web_assets.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "server/web_embedded.hpp"

namespace sanrl::server {
namespace {

std::string content_type_of(std::string_view name) {
  if (name.ends_with(".html")) return "text/html; charset=utf-8";
  if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
  if (name.ends_with(".css")) return "text/css; charset=utf-8";
  return "application/octet-stream";
}

}  // namespace

api::WebFiles embedded_web_files() {
  return [](std::string_view name) -> std::optional<api::WebFile> {
    for (const auto& f : web_embedded::all())
      if (f.name == name) return api::WebFile{content_type_of(name), std::string(f.data)};
    return std::nullopt;
  };
}

api::WebFiles directory_web_files(const std::string& directory) {
  if (!std::ifstream(directory + "/index.html"))
    throw std::runtime_error("--web-dir: \"" + directory + "\" holds no index.html");
  return [directory](std::string_view name) -> std::optional<api::WebFile> {
    std::ifstream in(directory + "/" + std::string(name), std::ios::binary);
    if (!in) return std::nullopt;
    std::ostringstream body;
    body << in.rdbuf();
    return api::WebFile{content_type_of(name), std::move(body).str()};
  };
}

}  // namespace sanrl::server
