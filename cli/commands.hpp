#pragma once
// The `sanrl` command line: each subcommand a function of its arguments and two streams,
// so tests and main() call the same code.
#include <iosfwd>
#include <string>
#include <vector>

namespace sanrl::cli {

// Exit codes: 0 success, 1 a failure while running, 2 bad usage or bad input.
inline constexpr int k_exit_ok = 0;
inline constexpr int k_exit_failure = 1;
inline constexpr int k_exit_usage = 2;

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace sanrl::cli
