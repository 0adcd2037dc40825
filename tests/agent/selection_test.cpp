// Action selection through the agent library: ε-greedy over executable modules only.
#include <map>
#include <memory>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/spreading.hpp"

namespace {

using namespace sanrl::agent;

// Five modules; in the state {A} only Step1, Step2 and Step3 are executable, while Jump
// (whose precondition B is false) receives the largest goal input of all.
std::shared_ptr<const SpreadingNetwork> five_modules() {
  auto net = network_from_json(nlohmann::json::parse(R"({
    "name": "five",
    "conditions": ["A", "B", "G", "H"],
    "modules": [
      {"name": "Step1", "pre": ["A"], "add": ["H"]},
      {"name": "Step2", "pre": ["A"], "add": ["H"]},
      {"name": "Step3", "pre": ["!G"], "add": ["B"]},
      {"name": "Jump", "pre": ["B"], "add": ["G"]},
      {"name": "Leap", "pre": ["B", "A"], "add": ["G"]}
    ],
    "goals": [{"name": "g", "literal": "G", "priority": 10.0}, {"name": "h", "literal": "H", "priority": 0.1}]
  })"));
  EXPECT_TRUE(net.ok()) << (net.ok() ? "" : net.error().what());
  return std::make_shared<const SpreadingNetwork>(std::move(net).value());
}

State state_a(const Network& net) {
  auto s = parse_state(net, "A");
  EXPECT_TRUE(s.ok());
  return s.value();
}

TEST(Selection, NonExecutableModulesGetActivationButAreNeverChosen) {
  auto net = five_modules();
  ActionSelector selector(net);
  selector.situate(state_a(net->network()), net->network().default_priorities());
  selector.spread_cycle();
  const auto jump = *net->network().find_module("Jump");
  const auto step1 = *net->network().find_module("Step1");
  EXPECT_GT(selector.activation()[static_cast<Eigen::Index>(jump)],
            selector.activation()[static_cast<Eigen::Index>(step1)]);
  Rng rng(1);
  for (double epsilon : {0.0, 0.5, 1.0}) {
    selector.reset();
    for (int i = 0; i < 2000; ++i) {
      auto sel = selector.decide(epsilon, rng);
      ASSERT_TRUE(sel.has_value());
      EXPECT_TRUE(selector.executable(sel->module)) << net->network().modules[sel->module].name;
      EXPECT_NE(sel->module, jump);
    }
  }
}

TEST(Selection, ExplorationDrawsUniformlyFromTheOtherExecutableModules) {
  auto net = five_modules();
  const auto& n = net->network();
  // Greedy, from rest, in {A}: which module wins?
  ActionSelector greedy(net);
  greedy.situate(state_a(n), n.default_priorities());
  Rng rng0(3);
  const auto winner = greedy.decide(0.0, rng0)->module;

  // With ε = 1 from rest every time, the winner is never the one chosen, and the other
  // executable modules come up about equally often.
  std::map<std::size_t, int> counts;
  Rng rng(11);
  const int trials = 3000;
  for (int i = 0; i < trials; ++i) {
    ActionSelector s(net);
    s.situate(state_a(n), n.default_priorities());
    auto sel = s.decide(1.0, rng);
    ASSERT_TRUE(sel && sel->explored);
    ++counts[sel->module];
  }
  EXPECT_EQ(counts.count(winner), 0U);
  EXPECT_EQ(counts.size(), 2U);  // the two other executable modules
  for (const auto& [module, count] : counts) {
    EXPECT_TRUE(greedy.executable(module));
    EXPECT_NEAR(count, trials / 2, trials / 10) << n.modules[module].name;
  }
}

TEST(Selection, OnlyExecutableModuleIsChosenEvenWhenExploring) {
  auto net = five_modules();
  const auto& n = net->network();
  auto s = parse_state(n, "G,!A").value();  // only Step1..3 need A or !G: nothing but... none
  ActionSelector selector(net);
  selector.situate(s, n.default_priorities());
  Rng rng(5);
  EXPECT_FALSE(selector.decide(1.0, rng).has_value()) << "no module is executable in {G}";

  auto only = parse_state(n, "").value();  // {}: only Step3 (pre !G) is executable
  selector.situate(only, n.default_priorities());
  for (int i = 0; i < 100; ++i) {
    auto sel = selector.decide(1.0, rng);
    ASSERT_TRUE(sel);
    EXPECT_EQ(n.modules[sel->module].name, "Step3");
    EXPECT_FALSE(sel->explored);
  }
}

TEST(Selection, ChosenModuleRestartsFromZeroAndThresholdResets) {
  auto net = five_modules();
  const auto& n = net->network();
  ActionSelector selector(net);
  selector.situate(state_a(n), n.default_priorities());
  Rng rng(2);
  auto sel = selector.decide(0.0, rng);
  ASSERT_TRUE(sel);
  EXPECT_EQ(selector.activation()[static_cast<Eigen::Index>(sel->module)], 0.0);
  EXPECT_EQ(selector.theta(), n.params.theta);
  EXPECT_GT(sel->cycles, 1U) << "from rest the threshold has to fall first";
}

}  // namespace

namespace {

TEST(State, HoldsBeyondTheFirstSixtyFourConditions) {
  using namespace sanrl::agent;
  State a(130), b(130);
  a.set(3, true);
  a.set(64, true);
  a.set(129, true);
  EXPECT_TRUE(a.condition(64));
  EXPECT_TRUE(a.holds(literal_of(129, false)));
  EXPECT_TRUE(a.holds(literal_of(128, true)));
  EXPECT_FALSE(a == b);
  b.set(3, true);
  b.set(64, true);
  b.set(129, true);
  EXPECT_TRUE(a == b);
  EXPECT_EQ(a.hash(), b.hash());
  b.set(64, false);
  EXPECT_FALSE(b.condition(64));
  EXPECT_FALSE(a == b);
}

}  // namespace
