#pragma once
// The browser dashboard's files: the bundle built from web/ and embedded in sanrld, or, for
// working on the dashboard, the files of a directory read on every request (--web-dir).
#include <string>

#include "api/router.hpp"

namespace sanrl::server {

api::WebFiles embedded_web_files();

// Throws std::runtime_error naming the directory when it holds no index.html.
api::WebFiles directory_web_files(const std::string& directory);

}  // namespace sanrl::server
