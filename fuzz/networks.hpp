#pragma once
// The built-in networks, parsed once, for the harnesses that try an input against each.
#include <vector>

#include "agent/network.hpp"
#include "sim/map.hpp"  // the built-ins: builtin_network_names, builtin_network_json

namespace sanrl::fuzz {

inline const std::vector<agent::Network>& builtin_networks() {
  static const auto all = [] {
    std::vector<agent::Network> out;
    for (const auto& name : sim::builtin_network_names())
      out.push_back(agent::parse_network(sim::builtin_network_json(name)).value());
    return out;
  }();
  return all;
}

}  // namespace sanrl::fuzz
