#include "agent/policy.hpp"

namespace sanrl::agent {

Policy::Policy(std::shared_ptr<const SpreadingNetwork> network)
    : net_(std::move(network)), priorities_(net_->network().default_priorities()) {}

std::optional<Error> Policy::set_priorities(std::vector<double> priorities) {
  const auto& goals = network().goals;
  if (priorities.size() != goals.size()) return Error{"priorities", "expected one priority per goal"};
  for (std::size_t g = 0; g < goals.size(); ++g)
    if (auto why = priority_error(priorities[g])) return Error{goals[g].name, *why};
  std::lock_guard lock(priorities_mutex_);
  priorities_ = std::move(priorities);
  return std::nullopt;
}

std::vector<double> Policy::priorities() const {
  std::lock_guard lock(priorities_mutex_);
  return priorities_;
}

ScriptedPolicy::ScriptedPolicy(std::shared_ptr<const SpreadingNetwork> network)
    : Policy(std::move(network)), zeros_(net_->module_count(), 0.0) {}

std::optional<Decision> ScriptedPolicy::decide(const State& s) {
  const auto x = greedy_choice(s);
  if (!x) return std::nullopt;
  return Decision{*x, false, network().executable(*x, s), 0, std::nullopt};
}

}  // namespace sanrl::agent
