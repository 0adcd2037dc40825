#pragma once
// A file a command-line option names, read whole; UsageError names the option when it cannot
// be read (a directory, missing, unreadable).
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "common/usage_error.hpp"

namespace sanrl {

inline std::string read_option_file(const std::string& option, const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw UsageError(option + ": \"" + path + "\" is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(option + ": cannot read \"" + path + "\": " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace sanrl
