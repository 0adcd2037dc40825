#pragma once
// The command line of a program (or subcommand) that takes flags only: sanrld, sanrl-simbot and
// every sanrl subcommand. A bare word is a typo or a missing --flag (`sanrld my.db`): refused,
// not dropped, or the program would go on with the defaults. Header-only; its users link
// Boost::program_options.
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "common/usage_error.hpp"

namespace sanrl {

inline boost::program_options::parsed_options parse_flags(const std::vector<std::string>& args,
                                                          const boost::program_options::options_description& desc) {
  namespace po = boost::program_options;
  auto parsed = po::command_line_parser(args)
                    .options(desc)
                    .style(po::command_line_style::unix_style ^ po::command_line_style::allow_guessing)
                    .run();
  for (const auto& o : parsed.options)
    if (o.position_key >= 0) throw UsageError("unexpected argument \"" + o.value.front() + "\" (flags are --name VALUE)");
  return parsed;
}

}  // namespace sanrl
