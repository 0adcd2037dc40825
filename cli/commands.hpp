#pragma once
// The `sanrl` command line: each subcommand a function of its arguments and two streams,
// so tests and main() call the same code.
#include <iosfwd>
#include <string>
#include <vector>

// UsageError and the exit codes: a bad argument is "sanrl <command>: <message>", exit 2.
#include "common/usage_error.hpp"

namespace sanrl::cli {

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace sanrl::cli
