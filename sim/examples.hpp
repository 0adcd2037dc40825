#pragma once
// The files of examples/ that are the built-in maps, networks and symbolic worlds (builtin.cpp),
// built into the library from those files (sim/CMakeLists.txt generates examples.cpp), so that
// each exists once.
#include <span>
#include <string_view>

namespace sanrl::sim::examples {

struct File {
  std::string_view name;  // the path under examples/: "maps/paper.json"
  std::string_view data;  // the file's bytes
};

std::span<const File> all();

}  // namespace sanrl::sim::examples
