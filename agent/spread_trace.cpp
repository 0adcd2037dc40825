#include "agent/spread_trace.hpp"

#include <nlohmann/json.hpp>

#include "agent/random.hpp"

namespace sanrl::agent {

using nlohmann::ordered_json;

bool write_spread(std::ostream& out, const std::shared_ptr<const SpreadingNetwork>& network, const SpreadQuery& query,
                  const std::function<bool()>& stop) {
  const auto& net = network->network();
  ActionSelector selector(network);
  if (query.state) {
    selector.situate(*query.state, query.priorities);
  } else {
    selector.situate_truths(query.truths, query.priorities);
  }
  Rng rng(query.seed);
  out << R"({"cycles":[)";
  for (long long k = 0; k < query.cycles; ++k) {
    if (stop && k % 64 == 63 && stop()) return false;
    selector.spread_cycle();
    // Appended, not activation[name] = ...: an ordered_json object looks a key up by a linear
    // search, which made a cycle O(modules²). Module names are unique (network_from_json).
    ordered_json activation = ordered_json::object();
    auto& by_name = activation.get_ref<ordered_json::object_t&>();
    by_name.reserve(net.modules.size());
    for (std::size_t x = 0; x < net.modules.size(); ++x)
      by_name.emplace_back(net.modules[x].name, selector.activation()[static_cast<Eigen::Index>(x)]);
    auto check = selector.check_candidates(0.0, rng);
    ordered_json cycle;
    cycle["activation"] = std::move(activation);
    cycle["theta"] = check.theta;
    cycle["selected"] = check.selected ? ordered_json(net.modules[*check.selected].name) : ordered_json(nullptr);
    if (k > 0) out << ',';
    out << cycle.dump();
    if (!out) return false;
  }
  out << "]}\n";
  return true;
}

RestChoice choose_at_rest(ActionSelector& selector, const State& state, const std::vector<double>& priorities, Rng& rng) {
  selector.reset();
  selector.situate(state, priorities);
  RestChoice choice;
  choice.executable = selector.executable_modules();
  if (auto selection = selector.decide(0.0, rng)) {
    choice.module = selection->module;
    choice.cycles = selection->cycles;
  } else if (!choice.executable.empty()) {
    choice.cycles = ActionSelector::k_max_cycles;
  }
  return choice;
}

}  // namespace sanrl::agent
