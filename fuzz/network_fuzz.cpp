// The network loader (agent/network.*): any text is a network or an error naming where it
// is wrong. A network that loads writes out (to_json) as a file that loads as the same
// network, and spreads: a few cycles from rest in the all-false state keep every
// activation finite.
#include <cmath>
#include <memory>

#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "fuzz/fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sanrl;
  auto network = agent::parse_network(fuzz::as_text(data, size));
  if (!network) {
    fuzz::check(!network.error().what().empty(), "a rejection says why");
    return 0;
  }
  const auto written = agent::to_json(network.value());
  auto again = agent::network_from_json(written);
  fuzz::check(again.ok(), "a loaded network's file loads");
  fuzz::check(agent::to_json(again.value()) == written, "a loaded network's file is the same network");

  auto state = agent::parse_state(network.value(), "");
  fuzz::check(state.ok(), "the all-false state parses");
  const auto priorities = network.value().default_priorities();
  auto shared = std::make_shared<const agent::SpreadingNetwork>(std::move(network).value());
  agent::ActionSelector selector(shared);
  selector.situate(state.value(), priorities);
  agent::Rng rng(1);
  for (int k = 0; k < 4; ++k) {
    selector.spread_cycle();
    for (double a : selector.activation()) fuzz::check(std::isfinite(a), "activations stay finite");
    (void)selector.check_candidates(0.0, rng);
  }
  return 0;
}
