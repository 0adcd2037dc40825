// `sanrl spread`'s --state, --priorities and --readings (agent::parse_state or parse_truths,
// parse_priorities and apply_readings, which cli/commands.cpp calls as they are): the input is
// the --state text, a newline, the --priorities text, a newline and the --readings text, tried
// on each built-in network and on the paper's network with sensed conditions. What parses
// situates the selector (truths when the state has one or readings are given, as the CLI does)
// and spreads as `sanrl spread` does, with finite activations.
#include <cmath>
#include <memory>
#include <optional>
#include <vector>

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
    // Enemy sensed through a ramp, and two conditions only sensors give (every activator kind).
    auto doc = nlohmann::json::parse(sanrl::sim::builtin_network_json("navigation"));
    doc["conditions"][1] = {{"name", "Enemy"},
                            {"sensor", "enemy_distance"},
                            {"activator", {{"kind", "ramp"}, {"from", 3}, {"to", 8}, {"inverse", true}}}};
    doc["conditions"].push_back({{"name", "HealthLow"}, {"sensor", "health"},
                                 {"activator", {{"kind", "threshold"}, {"at", 0.5}, {"inverse", true}}}});
    doc["conditions"].push_back({{"name", "Fire"}, {"sensor", "in_fire_range"}});
    doc["modules"][1]["pre"].push_back("HealthLow");
    out.push_back(std::make_shared<const sanrl::agent::SpreadingNetwork>(sanrl::agent::network_from_json(doc).value()));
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
  const auto rest = newline == text.npos ? std::string_view{} : text.substr(newline + 1);
  const auto second = rest.find('\n');
  const auto priorities_text = rest.substr(0, second);
  const auto readings_text = second == rest.npos ? std::string_view{} : rest.substr(second + 1);
  const bool truths = state_text.find('=') != state_text.npos || !readings_text.empty();
  for (const auto& shared : networks()) {
    const auto& network = shared->network();
    std::optional<agent::State> state;
    std::vector<double> truth;
    if (truths) {
      std::vector<bool> given;
      auto parsed = agent::parse_truths(network, state_text, &given);
      if (!parsed) {
        fuzz::check(!parsed.error().what().empty(), "a rejected --state says why");
        continue;
      }
      truth = std::move(parsed).value();
      if (auto e = agent::apply_readings(network, readings_text, truth, &given)) {
        fuzz::check(!e->what().empty(), "rejected --readings say why");
        continue;
      }
      for (double t : truth) fuzz::check(t >= 0 && t <= 1, "every truth is in [0, 1]");
    } else {
      auto parsed = agent::parse_state(network, state_text);
      if (!parsed) {
        fuzz::check(!parsed.error().what().empty(), "a rejected --state says why");
        continue;
      }
      state = std::move(parsed).value();
    }
    auto priorities = agent::parse_priorities(network, priorities_text);
    if (!priorities) fuzz::check(!priorities.error().what().empty(), "a rejected --priorities says why");
    if (!priorities) continue;
    fuzz::check(priorities.value().size() == network.goals.size(), "a priority per goal");
    for (double p : priorities.value()) fuzz::check(!agent::priority_error(p), "priorities are valid ones");
    agent::ActionSelector selector(shared);
    if (state) {
      selector.situate(*state, priorities.value());
    } else {
      selector.situate_truths(truth, priorities.value());
    }
    agent::Rng rng(0);
    for (int k = 0; k < 3; ++k) {
      selector.spread_cycle();
      for (double a : selector.activation()) fuzz::check(std::isfinite(a), "activations stay finite");
      (void)selector.check_candidates(0.0, rng);
    }
  }
  return 0;
}
