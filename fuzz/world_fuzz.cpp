// The symbolic world loader (sim/symbolic_world.*, a world of kind "symbolic" in a request):
// any text is checked against each built-in network (and the tests' door network) and is a domain or an error naming
// where it is wrong. A domain that loads writes out as one that loads as the same domain,
// and its world resets.
#include <vector>

#include <nlohmann/json.hpp>

#include "fuzz/fuzz.hpp"
#include "fuzz/networks.hpp"
#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace {

// tests/sim/symbolic_world_test.cpp's network, for the worlds its tests write.
constexpr const char* k_door = R"({
  "name": "door",
  "conditions": ["AtDoor", "Open", "Bell"],
  "modules": [
    {"name": "Walk", "pre": ["!AtDoor"], "add": ["AtDoor"]},
    {"name": "OpenDoor", "pre": ["AtDoor", "!Open"], "add": ["Open"]}
  ],
  "goals": [{"name": "open", "literal": "Open"}, {"name": "bells", "literal": "Bell"}]
})";

const std::vector<sanrl::agent::Network>& networks() {
  static const auto all = [] {
    auto out = sanrl::fuzz::builtin_networks();
    out.push_back(sanrl::agent::parse_network(k_door).value());
    return out;
  }();
  return all;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sanrl;
  const auto text = fuzz::as_text(data, size);
  for (const auto& network : networks()) {
    auto domain = sim::parse_symbolic_domain(text, network);
    if (!domain) {
      fuzz::check(!domain.error().what().empty(), "a rejection says why");
      continue;
    }
    const auto written = sim::to_json(domain.value());
    auto again = sim::symbolic_domain_from_json(written, network);
    fuzz::check(again.ok(), "a loaded domain's file loads");
    fuzz::check(sim::to_json(again.value()) == written, "a loaded domain's file is the same domain");
    sim::SymbolicWorld world(std::move(domain).value());
    world.reset(1);
  }
  return 0;
}
