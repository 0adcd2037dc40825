#pragma once
// The dashboard's files as built into sanrld: web_embedded.cpp, generated from web/dist by
// cmake/embed.cmake (web_none.cpp without SANRL_WEB).
#include <span>
#include <string_view>

namespace sanrl::server::web_embedded {

struct File {
  std::string_view name;  // "index.html", "app.js", "app.css"
  std::string_view data;
};

std::span<const File> all();

}  // namespace sanrl::server::web_embedded
