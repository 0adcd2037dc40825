#include "sim/policies.hpp"

#include <stdexcept>
#include <string>

namespace sanrl::sim {
namespace {

std::size_t require(std::optional<std::size_t> index, const char* what) {
  if (!index) throw std::invalid_argument(std::string("FixedPolicy: the network has no ") + what);
  return *index;
}

}  // namespace

std::string_view to_string(FixedPolicyKind kind) {
  return kind == FixedPolicyKind::always_go ? "always-go" : "hide-when-enemy";
}

std::optional<FixedPolicyKind> fixed_policy_from_string(std::string_view name) {
  if (name == "always-go") return FixedPolicyKind::always_go;
  if (name == "hide-when-enemy") return FixedPolicyKind::hide_when_enemy;
  return std::nullopt;
}

std::vector<std::string_view> fixed_policy_names() { return {"always-go", "hide-when-enemy"}; }

FixedPolicy::FixedPolicy(std::shared_ptr<const agent::SpreadingNetwork> network, FixedPolicyKind policy)
    : ScriptedPolicy(std::move(network)),
      policy_(policy),
      go_to_target_(require(this->network().find_module("GoToTarget"), "module GoToTarget")),
      hide_(require(this->network().find_module("Hide"), "module Hide")),
      enemy_(require(this->network().find_condition("Enemy"), "condition Enemy")) {}

std::optional<std::size_t> FixedPolicy::greedy_choice(const agent::State& s) const {
  if (policy_ == FixedPolicyKind::hide_when_enemy && s.condition(enemy_)) return hide_;
  return go_to_target_;
}

}  // namespace sanrl::sim
