#pragma once
// The two fixed policies the learners choose between on the paper's map (Figure 5):
// (a) "always-go", GoToTarget in every state, and (b) "hide-when-enemy", Hide whenever
// Enemy holds and GoToTarget otherwise. Scripted policies: agent::run_episode runs them
// exactly like SAN-RL and Q-learning (decisions at the same points); they never learn.
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "agent/policy.hpp"

namespace sanrl::sim {

enum class FixedPolicyKind { always_go, hide_when_enemy };
std::string_view to_string(FixedPolicyKind kind);                              // "always-go", ...
std::optional<FixedPolicyKind> fixed_policy_from_string(std::string_view name);  // nullopt if unknown
std::vector<std::string_view> fixed_policy_names();

class FixedPolicy final : public agent::ScriptedPolicy {
 public:
  // The network must have the modules GoToTarget and Hide and the condition Enemy (the
  // navigation network does); std::invalid_argument otherwise.
  FixedPolicy(std::shared_ptr<const agent::SpreadingNetwork> network, FixedPolicyKind policy);

  [[nodiscard]] FixedPolicyKind policy() const { return policy_; }
  [[nodiscard]] std::string_view name() const { return to_string(policy_); }

  [[nodiscard]] std::optional<std::size_t> greedy_choice(const agent::State& s) const override;

 private:
  FixedPolicyKind policy_;
  std::size_t go_to_target_, hide_, enemy_;  // module, module, condition indices in the network
};

}  // namespace sanrl::sim
