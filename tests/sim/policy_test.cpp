// The two fixed policies of Figure 5 run through agent::run_episode (their evaluation:
// tests/experiments/evaluate_test.cpp).
#include <optional>
#include <set>
#include <type_traits>
#include <stdexcept>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/learner.hpp"
#include "sim/policies.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace {

using namespace sanrl::sim;
using namespace sanrl::sim::test;
using sanrl::agent::Decision;
using sanrl::agent::State;

struct Decisions : sanrl::agent::EpisodeObserver {
  std::vector<std::pair<bool, std::size_t>> made;  // (Enemy held, module chosen)
  void on_decision(const State& s, const Decision& d, std::span<const double>) override {
    made.emplace_back(s.condition(1), d.module);  // navigation: conditions AtTarget, Enemy
  }
};

constexpr std::size_t k_go = 0, k_hide_module = 1;  // modules of the navigation network

TEST(FixedPolicy, NamesAndKinds) {
  EXPECT_EQ(fixed_policy_from_string("always-go"), FixedPolicyKind::always_go);
  EXPECT_EQ(fixed_policy_from_string("hide-when-enemy"), FixedPolicyKind::hide_when_enemy);
  EXPECT_FALSE(fixed_policy_from_string("hide").has_value());
  for (auto name : fixed_policy_names()) EXPECT_EQ(to_string(*fixed_policy_from_string(name)), name);
  FixedPolicy p(navigation_network(), FixedPolicyKind::hide_when_enemy);
  EXPECT_EQ(p.name(), "hide-when-enemy");
  EXPECT_EQ(p.policy(), FixedPolicyKind::hide_when_enemy);
}

TEST(FixedPolicy, NeedsTheNavigationModules) {
  auto other = sanrl::agent::parse_network(R"({"name": "n", "conditions": ["A"],
      "modules": [{"name": "M", "pre": [], "add": ["A"]}], "goals": []})");
  ASSERT_TRUE(other.ok()) << other.error().what();
  EXPECT_THROW(FixedPolicy(std::make_shared<const sanrl::agent::SpreadingNetwork>(std::move(other).value()),
                           FixedPolicyKind::always_go),
               std::invalid_argument);
}

TEST(FixedPolicy, AlwaysGoChoosesGoToTargetAtEveryDecision) {
  PolicyHarness h(FixedPolicyKind::always_go, *builtin_map("paper"));
  Decisions d;
  const auto r = h.run(4, &d);
  // Decisions at the start, on entering and on leaving the sensor range (if alive).
  ASSERT_GE(d.made.size(), 2U);
  EXPECT_EQ(r.decisions, d.made.size());
  EXPECT_EQ(r.wasted_decisions, 0U);
  for (const auto& [enemy, module] : d.made) EXPECT_EQ(module, k_go);
  EXPECT_TRUE(d.made[1].first);  // the second decision is the enemy coming into view
}

TEST(FixedPolicy, HideWhenEnemyHidesExactlyWhileAnEnemyIsInRange) {
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  Decisions d;
  const auto r = h.run(4, &d);
  EXPECT_EQ(h.world.outcome(), Outcome::reached);
  std::set<std::size_t> modules;
  for (const auto& [enemy, module] : d.made) {
    EXPECT_EQ(module, enemy ? k_hide_module : k_go);
    modules.insert(module);
  }
  EXPECT_EQ(modules.size(), 2U);
  EXPECT_EQ(r.wasted_decisions, 0U);
}

// A scripted policy, no learner: training episodes change nothing. A SAN-RL learner in the
// same training episodes changes its values (so they are episodes one learns from), while the
// fixed policy keeps choosing by its rule, never explores, and repeats an episode exactly.
TEST(FixedPolicy, NeverLearns) {
  static_assert(!std::is_base_of_v<sanrl::agent::Learner, FixedPolicy>);
  using sanrl::agent::EpisodeMode;
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  auto learner = sanrl::agent::make_learner(sanrl::agent::LearnerKind::san_rl, h.net, {}, 3);
  std::vector<State> states;
  for (const char* literals : {"", "Enemy", "AtTarget", "AtTarget,Enemy"})
    states.push_back(sanrl::agent::parse_state(h.net->network(), literals).value());
  auto choices = [&](const sanrl::agent::Policy& p) {
    std::vector<std::optional<std::size_t>> out;
    for (const auto& st : states) out.push_back(p.greedy_choice(st));
    return out;
  };
  const std::vector<std::optional<std::size_t>> rule = {k_go, k_hide_module, k_go, k_hide_module};
  ASSERT_EQ(choices(h.policy), rule);
  const auto learner_before = learner->q_table().rows();
  const auto first = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, EpisodeMode::train);
  EXPECT_EQ(first.outcome, to_string(h.world.outcome()));
  EXPECT_EQ(first.duration, h.world.time());

  Decisions d;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const auto fixed = sanrl::agent::run_episode(h.policy, h.world, h.binding, seed, EpisodeMode::train, &d);
    EXPECT_EQ(fixed.explored_decisions, 0U) << "seed " << seed << ": a fixed policy never explores";
    (void)sanrl::agent::run_episode(*learner, h.world, h.binding, seed, EpisodeMode::train);
  }
  EXPECT_NE(learner->q_table().rows(), learner_before) << "the episodes are ones a learner learns from";
  ASSERT_GT(d.made.size(), 30U);
  std::set<bool> enemy_seen;
  for (const auto& [enemy, module] : d.made) {
    EXPECT_EQ(module, enemy ? k_hide_module : k_go) << "every training decision is the rule's";
    enemy_seen.insert(enemy);
  }
  EXPECT_EQ(enemy_seen.size(), 2U) << "decisions with and without an enemy";
  EXPECT_EQ(choices(h.policy), rule) << "its greedy choices are still the rule";
  for (double a : h.policy.activation()) EXPECT_EQ(a, 0.0);

  const auto again = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, EpisodeMode::train);
  EXPECT_EQ(again.reward, first.reward);
  EXPECT_EQ(again.components, first.components);
  EXPECT_EQ(again.outcome, first.outcome);
  EXPECT_EQ(again.decisions, first.decisions);
  EXPECT_EQ(again.ticks, first.ticks);
}

}  // namespace
