#pragma once
// The `sanrl` command line: each subcommand a function of its arguments and two streams,
// so tests and main() call the same code.
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/map.hpp"

namespace sanrl::cli {

// Exit codes: 0 success, 1 a failure while running, 2 bad usage or bad input.
inline constexpr int k_exit_ok = 0;
inline constexpr int k_exit_failure = 1;
inline constexpr int k_exit_usage = 2;

// A bad argument or input, reported as "<program> <command>: <message>" with exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A map file, or the name of a built-in map ("paper", "fig6"); UsageError names --map.
sim::Map load_map(const std::string& path);

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace sanrl::cli
