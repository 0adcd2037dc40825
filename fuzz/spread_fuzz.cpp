// `sanrl spread`'s --state and --priorities (agent::parse_state and parse_priorities, which
// cli/commands.cpp calls as they are): the input is the --state text, a newline, and the
// --priorities text, tried on each built-in network. What parses situates the selector and
// spreads as `sanrl spread` does, with finite activations.
#include <cmath>
#include <memory>

#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "fuzz/fuzz.hpp"
#include "fuzz/networks.hpp"

namespace {

const std::vector<std::shared_ptr<const sanrl::agent::SpreadingNetwork>>& networks() {
  static const auto all = [] {
    std::vector<std::shared_ptr<const sanrl::agent::SpreadingNetwork>> out;
    for (const auto& network : sanrl::fuzz::builtin_networks())
      out.push_back(std::make_shared<const sanrl::agent::SpreadingNetwork>(network));
    return out;
  }();
  return all;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sanrl;
  const auto text = fuzz::as_text(data, size);
  const auto newline = text.find('\n');
  const auto state_text = text.substr(0, newline);
  const auto priorities_text = newline == text.npos ? std::string_view{} : text.substr(newline + 1);
  for (const auto& shared : networks()) {
    const auto& network = shared->network();
    auto state = agent::parse_state(network, state_text);
    auto priorities = agent::parse_priorities(network, priorities_text);
    if (!state) fuzz::check(!state.error().what().empty(), "a rejected --state says why");
    if (!priorities) fuzz::check(!priorities.error().what().empty(), "a rejected --priorities says why");
    if (!state || !priorities) continue;
    fuzz::check(priorities.value().size() == network.goals.size(), "a priority per goal");
    for (double p : priorities.value()) fuzz::check(!agent::priority_error(p), "priorities are valid ones");
    agent::ActionSelector selector(shared);
    selector.situate(state.value(), priorities.value());
    agent::Rng rng(0);
    for (int k = 0; k < 3; ++k) {
      selector.spread_cycle();
      for (double a : selector.activation()) fuzz::check(std::isfinite(a), "activations stay finite");
      (void)selector.check_candidates(0.0, rng);
    }
  }
  return 0;
}
