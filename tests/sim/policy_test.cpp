// The two fixed policies of Figure 5 run through agent::run_episode (their evaluation:
// tests/experiments/evaluate_test.cpp).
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

// A scripted policy, no learner: training changes nothing, the same seed gives the same
// episode; and the episode's result carries the world's outcome and time.
TEST(FixedPolicy, NeverLearns) {
  static_assert(!std::is_base_of_v<sanrl::agent::Learner, FixedPolicy>);
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  const auto first = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, sanrl::agent::EpisodeMode::train);
  EXPECT_EQ(first.outcome, to_string(h.world.outcome()));
  EXPECT_EQ(first.duration, h.world.time());
  for (std::uint64_t seed = 0; seed < 5; ++seed)
    sanrl::agent::run_episode(h.policy, h.world, h.binding, seed, sanrl::agent::EpisodeMode::train);
  const auto again = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, sanrl::agent::EpisodeMode::train);
  EXPECT_EQ(again.reward, first.reward);
  EXPECT_EQ(again.decisions, first.decisions);
  EXPECT_EQ(again.ticks, first.ticks);
}

}  // namespace
