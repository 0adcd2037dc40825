// The symbolic world: a network's modules with durations and success rates, exogenous events,
// per-goal rewards; its document's validation (every error names its field); the built-in
// office domain; and the learners running in it through the ordinary episode loop.
#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/agent.hpp"
#include "agent/episode.hpp"
#include "agent/network.hpp"
#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace {

using namespace sanrl;
using namespace sanrl::sim;
using nlohmann::json;

// Walk to the door (2 s), then open it; a bell rings now and then.
constexpr const char* k_network = R"({
  "name": "door",
  "conditions": ["AtDoor", "Open", "Bell"],
  "modules": [
    {"name": "Walk", "pre": ["!AtDoor"], "add": ["AtDoor"]},
    {"name": "OpenDoor", "pre": ["AtDoor", "!Open"], "add": ["Open"]}
  ],
  "goals": [{"name": "open", "literal": "Open"}, {"name": "bells", "literal": "Bell"}]
})";

agent::Network door_network() { return agent::parse_network(k_network).value(); }

json door_world() {
  return json::parse(R"({
    "kind": "symbolic", "name": "door", "tick": 0.5, "horizon": 10, "idle_time": 1,
    "modules": [{"name": "Walk", "duration": 2, "success": 1}, {"name": "OpenDoor", "duration": 1, "success": 1}],
    "rewards": [{"goal": "open", "kind": "time"}, {"goal": "bells", "kind": "count", "target": 2}],
    "until": "horizon"
  })");
}

SymbolicWorld world_of(const json& doc) {
  auto d = symbolic_domain_from_json(doc, door_network());
  if (!d) ADD_FAILURE() << d.error().what();
  return SymbolicWorld(std::move(d).value());
}

// Ticks until the running module halts (or the episode ends); returns the ticks.
int run_until_halted(SymbolicWorld& w) {
  int n = 0;
  while (!w.halted() && !w.episode_over()) {
    w.tick();
    ++n;
  }
  return n;
}

constexpr std::size_t k_walk = 0, k_open_door = 1, k_at_door = 0, k_open = 1, k_bell = 2;

TEST(SymbolicWorld, AModuleTakesItsDurationThenItsAddListHolds) {
  auto w = world_of(door_world());
  w.reset(1);
  EXPECT_FALSE(w.condition(k_at_door));
  w.start(k_walk);
  EXPECT_EQ(run_until_halted(w), 4) << "2 s at 0.5 s a tick";
  EXPECT_TRUE(w.condition(k_at_door));
  EXPECT_DOUBLE_EQ(w.time(), 2.0);
  w.start(k_open_door);
  EXPECT_EQ(run_until_halted(w), 2);
  EXPECT_TRUE(w.condition(k_open));
  ASSERT_TRUE(w.first_achieved()[0]);
  EXPECT_DOUBLE_EQ(*w.first_achieved()[0], 3.0);
  while (!w.episode_over()) w.tick();
  EXPECT_DOUBLE_EQ(w.reward_component(0), -3.0 / 10.0) << "time: -t / horizon";
  EXPECT_DOUBLE_EQ(w.reward_component(1), -1.0) << "no bell rang: 0 of 2";
  EXPECT_EQ(w.outcome(), "horizon");
}

// A duration past any horizon never completes, however large: not one tick (a double past 2^64
// converted to a tick count was undefined, and gave 0 on x86).
TEST(SymbolicWorld, AModuleLongerThanTheHorizonNeverCompletes) {
  for (const double duration : {100.0, 4.7e18, 9.3e18, 1e300}) {
    auto doc = door_world();
    doc["modules"][0]["duration"] = duration;
    auto w = world_of(doc);
    w.reset(1);
    w.start(k_walk);
    EXPECT_EQ(run_until_halted(w), 20) << duration << ": the 10 s horizon at 0.5 s a tick";
    EXPECT_FALSE(w.condition(k_at_door)) << duration;
    EXPECT_EQ(w.outcome(), "horizon") << duration;
  }
}

TEST(SymbolicWorld, StartingTheRunningModuleAgainContinuesIt) {
  auto w = world_of(door_world());
  w.reset(1);
  w.start(k_walk);
  w.tick();
  w.start(k_walk);  // a decision forced by an event picked it again
  EXPECT_EQ(run_until_halted(w), 3);
}

TEST(SymbolicWorld, AModuleThatCannotRunIdlesForIdleTimeAndChangesNothing) {
  auto w = world_of(door_world());
  w.reset(1);
  w.start(k_open_door);  // not at the door
  EXPECT_EQ(run_until_halted(w), 2) << "idle_time 1 s";
  EXPECT_FALSE(w.condition(k_open));
}

// How a run ended, as sanrl-simbot reports it (an action's result): succeeded, failed (the success
// rate), idled (not executable), or interrupted (a precondition taken away while it ran).
TEST(SymbolicWorld, ItSaysHowTheModuleThatHaltedEnded) {
  auto doc = door_world();
  doc["modules"][1]["success"] = 0;
  auto w = world_of(doc);
  w.reset(1);
  EXPECT_EQ(w.last_end(), ModuleEnd::none);
  w.start(k_walk);
  w.tick();
  EXPECT_EQ(w.last_end(), ModuleEnd::none) << "still running";
  EXPECT_DOUBLE_EQ(w.running_for(), 0.5);
  run_until_halted(w);
  EXPECT_EQ(w.last_end(), ModuleEnd::succeeded);
  EXPECT_DOUBLE_EQ(w.running_for(), 0) << "nothing runs";
  w.start(k_open_door);
  run_until_halted(w);
  EXPECT_EQ(w.last_end(), ModuleEnd::failed);
  EXPECT_EQ(w.failures(), 1U);
  w.start(k_walk);  // already at the door
  run_until_halted(w);
  EXPECT_EQ(w.last_end(), ModuleEnd::idled);
  w.tick();
  EXPECT_EQ(w.last_end(), ModuleEnd::none) << "only the tick a module halted at";

  // An event that takes Walk's precondition (!AtDoor) away: a teleport to the door.
  auto teleport = door_world();
  teleport["events"] = {{{"name", "teleport"}, {"literal", "AtDoor"}, {"rate", 1e6}}};
  auto t = world_of(teleport);
  t.reset(1);
  t.start(k_walk);
  t.tick();  // the event fires at the end of this tick
  run_until_halted(t);
  EXPECT_EQ(t.last_end(), ModuleEnd::interrupted);
  EXPECT_STREQ(to_string(ModuleEnd::interrupted), "interrupted");
}

TEST(SymbolicWorld, EffectsCanBeOverriddenAndTheEpisodeEndsWhenEverythingIsAchieved) {
  auto doc = door_world();
  doc["modules"][0]["effects"] = {"AtDoor", "Open"};  // a door that opens as you walk up
  doc["rewards"] = json::array();                     // both goals: time to achieve them
  doc["initial"] = {"Bell"};
  doc.erase("until");
  auto w = world_of(doc);
  w.reset(1);
  EXPECT_TRUE(w.condition(k_bell));
  w.start(k_walk);
  run_until_halted(w);
  EXPECT_TRUE(w.condition(k_open));
  EXPECT_TRUE(w.episode_over()) << "until achieved: nothing more to gain";
  EXPECT_EQ(w.outcome(), "achieved");
  EXPECT_DOUBLE_EQ(w.reward_component(1), 0.0) << "the bell held from the start";
}

TEST(SymbolicWorld, SuccessRatesAreDrawnFromTheSeed) {
  auto doc = door_world();
  doc["modules"][0]["success"] = 0.3;
  auto w = world_of(doc);
  int arrived = 0;
  const int n = 4000;
  std::string first_run, second_run;
  for (int e = 0; e < n; ++e) {
    w.reset(agent::mix_seed(7, static_cast<std::uint64_t>(e)));
    w.start(k_walk);
    run_until_halted(w);
    arrived += w.condition(k_at_door);
    first_run += w.condition(k_at_door) ? '1' : '0';
  }
  for (int e = 0; e < n; ++e) {
    w.reset(agent::mix_seed(7, static_cast<std::uint64_t>(e)));
    w.start(k_walk);
    run_until_halted(w);
    second_run += w.condition(k_at_door) ? '1' : '0';
  }
  EXPECT_EQ(first_run, second_run) << "the same seeds, the same outcomes";
  // 0.3 ± 4.4 sd (sd = √(0.3·0.7/4000) ≈ 0.0072)
  EXPECT_NEAR(arrived / double(n), 0.3, 0.032);
  EXPECT_EQ(w.failures(), w.condition(k_at_door) ? 0u : 1u) << "a failed walk is counted";
}

TEST(SymbolicWorld, AnEventMakesItsLiteralTrueAtItsRate) {
  auto doc = door_world();
  doc["events"] = {{{"name", "ring"}, {"literal", "Bell"}, {"rate", 0.2}}};
  doc["horizon"] = 100;
  auto w = world_of(doc);
  // Exponential waiting at 0.2 / s, drawn per 0.5 s tick: P(by t) = 1 − exp(−0.2 t) at whole ticks.
  int by_5s = 0;
  const int n = 4000;
  for (int e = 0; e < n; ++e) {
    w.reset(agent::mix_seed(3, static_cast<std::uint64_t>(e)));
    for (int t = 0; t < 10; ++t) w.tick();
    by_5s += w.condition(k_bell);
    EXPECT_EQ(w.event_counts()[0], w.condition(k_bell) ? 1u : 0u) << "it fires only while Bell is false";
  }
  EXPECT_NEAR(by_5s / double(n), 1 - std::exp(-1.0), 0.035);
  // A count goal: each rising edge of its literal; Bell stays true, so one achievement.
  w.reset(5);
  while (!w.episode_over()) w.tick();
  EXPECT_EQ(w.achievements()[1], 1u);
  EXPECT_DOUBLE_EQ(w.reward_component(1), -0.5) << "1 of target 2";
}

// ---- the document's validation ----

std::string error_of(const json& doc) {
  auto d = symbolic_domain_from_json(doc, door_network());
  return d ? std::string("(accepted)") : d.error().what();
}

TEST(SymbolicWorldFile, ErrorsNameTheField) {
  auto with = [](auto edit) {
    auto doc = door_world();
    edit(doc);
    return error_of(doc);
  };
  EXPECT_EQ(with([](json& d) { d["modules"][1]["success"] = 1.5; }), "modules[1].success: must be in [0, 1]");
  EXPECT_EQ(with([](json& d) { d["modules"][0]["duration"] = 0; }), "modules[0].duration: must be > 0");
  EXPECT_EQ(with([](json& d) { d["modules"][1]["name"] = "Fly"; }),
            "modules[1].name: the network \"door\" has no module \"Fly\"");
  EXPECT_EQ(with([](json& d) { d["modules"][1]["name"] = "Walk"; }),
            "modules[1].name: module \"Walk\" is listed twice");
  EXPECT_EQ(with([](json& d) { d["modules"][0]["effects"] = {"Open", "Opn"}; }),
            "modules[0].effects[1]: unknown condition \"Opn\"");
  EXPECT_EQ(with([](json& d) { d["modules"][0]["speed"] = 2; }).substr(0, 32), "modules[0].speed: unknown key (e");
  EXPECT_EQ(with([](json& d) { d["events"] = {{{"name", "ring"}, {"literal", "!Bel"}, {"rate", 1}}}; }),
            "events[0].literal: unknown condition \"Bel\"");
  EXPECT_EQ(with([](json& d) { d["events"] = {{{"name", "ring"}, {"literal", "Bell"}, {"rate", -1}}}; }),
            "events[0].rate: must be >= 0");
  EXPECT_EQ(with([](json& d) { d["rewards"][1]["kind"] = "money"; }),
            "rewards[1].kind: expected \"time\" or \"count\", got \"money\"");
  EXPECT_EQ(with([](json& d) { d["rewards"][0]["target"] = 3; }),
            "rewards[0].target: only a reward of kind \"count\" has a target");
  EXPECT_EQ(with([](json& d) { d["rewards"][0]["goal"] = "close"; }),
            "rewards[0].goal: the network \"door\" has no goal \"close\"");
  EXPECT_EQ(with([](json& d) { d["initial"] = {"Open", "!Open"}; }),
            "initial[1]: \"!Open\" contradicts \"Open\" in the same list");
  EXPECT_EQ(with([](json& d) { d.erase("horizon"); }), "horizon: missing required key");
  EXPECT_EQ(with([](json& d) { d["tick"] = 20; }), "tick: must not exceed horizon");
  EXPECT_EQ(with([](json& d) { d["kind"] = "sim"; }), "kind: expected \"symbolic\", got \"sim\"");
  EXPECT_EQ(with([](json& d) { d["until"] = 3; }), "until: expected \"achieved\" or \"horizon\", got a number");
  EXPECT_EQ(error_of(json::array()), "(document): expected an object, got an array");
  auto bad_text = parse_symbolic_domain(R"({"name": "door", "horizon": 1e999})", door_network());
  ASSERT_FALSE(bad_text.ok());
  EXPECT_EQ(bad_text.error().path, "horizon");
}

TEST(SymbolicWorldFile, WrittenOutItReadsBackTheSame) {
  auto d = symbolic_domain_from_json(door_world(), door_network()).value();
  const auto written = to_json(d);
  EXPECT_EQ(written["modules"][0]["effects"], json({"AtDoor"})) << "the add list, completed";
  auto again = symbolic_domain_from_json(written, door_network());
  ASSERT_TRUE(again.ok()) << again.error().what();
  EXPECT_EQ(to_json(again.value()), written);
}

// ---- quantities: the declared numeric state ----

// A rover works until its battery runs low, then recharges. BatteryLow is sensed from the
// world's quantity battery (an inverse ramp, true below 0.3); Recharge adds !BatteryLow in the
// network, and in the world it adds charge.
constexpr const char* k_rover_network = R"({
  "name": "rover",
  "conditions": ["Done", {"name": "BatteryLow", "sensor": "battery",
                          "activator": {"kind": "ramp", "from": 0.2, "to": 0.4, "inverse": true}}],
  "modules": [
    {"name": "Work", "pre": ["!BatteryLow", "!Done"], "add": ["Done"]},
    {"name": "Recharge", "pre": ["BatteryLow"], "add": ["!BatteryLow"]}
  ],
  "goals": [{"name": "done", "literal": "Done"}]
})";

agent::Network rover_network() { return agent::parse_network(k_rover_network).value(); }

json rover_world() {
  return json::parse(R"({
    "name": "rover", "tick": 0.5, "horizon": 30,
    "quantities": [{"name": "battery", "initial": 0.25, "min": 0, "max": 1, "rate": -0.01}],
    "modules": [{"name": "Work", "duration": 2, "changes": {"battery": -0.2}},
                {"name": "Recharge", "duration": 1, "changes": {"battery": 0.6}}]
  })");
}

constexpr std::size_t k_work = 0, k_recharge = 1, k_done = 0, k_battery_low = 1;

TEST(SymbolicQuantities, DriftAndModulesChangeThemAndTheSensedConditionFollows) {
  auto d = symbolic_domain_from_json(rover_world(), rover_network());
  ASSERT_TRUE(d.ok()) << d.error().what();
  EXPECT_TRUE(d.value().modules[k_recharge].effects.empty()) << "its add list is the sensor's, not the world's";
  SymbolicWorld w(std::move(d).value());
  EXPECT_EQ(w.sensor_names(), std::vector<std::string>{"battery"});
  EXPECT_DOUBLE_EQ(w.sensor(0), 0.25);
  EXPECT_TRUE(w.condition(k_battery_low)) << "0.25 on the ramp 0.4 -> 0.2 is 3/4 true";
  w.start(k_recharge);
  EXPECT_EQ(run_until_halted(w), 2);
  EXPECT_NEAR(w.sensor(0), 0.25 - 2 * 0.005 + 0.6, 1e-12) << "two ticks of drift, then the charge";
  EXPECT_FALSE(w.condition(k_battery_low));
  w.start(k_recharge);  // not executable now: it idles its second, and only the drift changes
  EXPECT_EQ(run_until_halted(w), 2);
  EXPECT_NEAR(w.sensor(0), 0.84 - 2 * 0.005, 1e-12);
  w.start(k_work);
  EXPECT_EQ(run_until_halted(w), 4);
  EXPECT_NEAR(w.sensor(0), 0.83 - 4 * 0.005 - 0.2, 1e-12);
  EXPECT_TRUE(w.condition(k_done));
  EXPECT_TRUE(w.episode_over()) << "everything achieved";
  w.reset(1);
  EXPECT_DOUBLE_EQ(w.sensor(0), 0.25) << "each episode starts from initial";
  EXPECT_TRUE(w.condition(k_battery_low));
  // Bounds hold: drained by the drift alone over the horizon, it stops at min.
  auto drained = rover_world();
  drained["quantities"][0]["rate"] = -1;
  SymbolicWorld empty(symbolic_domain_from_json(drained, rover_network()).value());
  for (int i = 0; i < 10; ++i) empty.tick();
  EXPECT_EQ(empty.sensor(0), 0.0);
  // Unbounded, a quantity stays a finite number.
  auto huge = rover_world();
  huge["quantities"][0] = {{"name", "battery"}, {"rate", 1.7e308}};
  SymbolicWorld overflowing(symbolic_domain_from_json(huge, rover_network()).value());
  for (int i = 0; i < 10; ++i) overflowing.tick();
  EXPECT_TRUE(std::isfinite(overflowing.sensor(0))) << overflowing.sensor(0);
  auto above = rover_world();
  above["quantities"][0] = {{"name", "battery"}, {"min", 1}, {"max", 2}};
  EXPECT_EQ(symbolic_domain_from_json(above, rover_network()).value().quantities[0].initial, 1.0)
      << "left out, initial is 0 within the bounds";
  auto full = rover_world();
  full["quantities"][0]["initial"] = 0.9;
  full["modules"][1]["changes"]["battery"] = 5;
  full["quantities"][0]["rate"] = 0;
  SymbolicWorld capped(symbolic_domain_from_json(full, rover_network()).value());
  capped.start(k_work);
  run_until_halted(capped);
  EXPECT_NEAR(capped.sensor(0), 0.7, 1e-12);
}

// The episode loop reads the quantity through the activator: a learner works, recharges when
// low and finishes; a network that reads a sensor the world lacks is refused, naming it.
TEST(SymbolicQuantities, ALearnerReadsThemAsSensors) {
  const auto net = rover_network();
  SymbolicWorld world(symbolic_domain_from_json(rover_world(), net).value());
  const auto binding = agent::WorldBinding::bind(net, world);
  ASSERT_TRUE(binding.ok()) << binding.error().what();
  agent::Agent a(agent::make_learner(agent::LearnerKind::san_rl, std::make_shared<const agent::SpreadingNetwork>(net),
                                     agent::default_params(agent::LearnerKind::san_rl), 3),
                 3);
  int done = 0;
  for (int e = 0; e < 20; ++e) {
    a.run_episode(world, binding.value(), agent::EpisodeMode::test);
    done += world.outcome() == "achieved";
    EXPECT_GT(world.sensor(0), 0.3) << "recharged before the work";
  }
  EXPECT_EQ(done, 20);
  json other = json::parse(k_rover_network);
  other["conditions"][1]["sensor"] = "fuel";
  const auto fuel = agent::parse_network(other.dump()).value();
  SymbolicWorld w(symbolic_domain_from_json(rover_world(), fuel).value());
  const auto refused = agent::WorldBinding::bind(fuel, w);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().message, R"(the world provides no sensor "fuel" (it provides battery))");
}

TEST(SymbolicQuantities, ErrorsNameTheFieldAndTheyAreWrittenOut) {
  auto error = [](auto edit) {
    auto doc = rover_world();
    edit(doc);
    auto d = symbolic_domain_from_json(doc, rover_network());
    return d.ok() ? std::string("ok") : d.error().what();
  };
  EXPECT_EQ(error([](json& d) { d["quantities"][0]["name"] = "bad name"; }),
            "quantities[0].name: invalid quantity name \"bad name\"");
  EXPECT_EQ(error([](json& d) { d["quantities"].push_back({{"name", "battery"}}); }),
            "quantities[1].name: quantity \"battery\" is listed twice");
  EXPECT_EQ(error([](json& d) { d["quantities"][0]["max"] = -1; }), "quantities[0].max: must not be below min");
  EXPECT_EQ(error([](json& d) { d["quantities"][0]["initial"] = 2; }), "quantities[0].initial: must be within min and max");
  EXPECT_EQ(error([](json& d) { d["quantities"][0]["rate"] = "fast"; }), "quantities[0].rate: expected a number, got a string");
  EXPECT_EQ(error([](json& d) { d["quantities"][0]["unit"] = "V"; }).substr(0, 38), "quantities[0].unit: unknown key (expec");
  EXPECT_EQ(error([](json& d) { d["quantities"] = json::object(); }), "quantities: expected an array, got an object");
  EXPECT_EQ(error([](json& d) { d["modules"][1]["changes"] = {{"fuel", 1}}; }),
            "modules[1].changes.fuel: no quantity \"fuel\" (it has battery)");
  EXPECT_EQ(error([](json& d) { d["modules"][1]["changes"]["battery"] = nullptr; }),
            "modules[1].changes.battery: expected a number, got null");
  EXPECT_EQ(error([](json& d) { d["modules"][1]["changes"] = json::array(); }),
            "modules[1].changes: expected an object, got an array");
  EXPECT_EQ(error([](json& d) { d["initial"] = {"BatteryLow"}; }),
            "initial[0]: \"BatteryLow\" is read from the sensor \"battery\": the world cannot set it");
  EXPECT_EQ(error([](json& d) { d["modules"][1]["effects"] = {"!BatteryLow"}; }),
            "modules[1].effects[0]: \"BatteryLow\" is read from the sensor \"battery\": the world cannot set it");
  EXPECT_EQ(error([](json& d) { d["events"] = {{{"name", "drain"}, {"literal", "BatteryLow"}, {"rate", 1}}}; }),
            "events[0].literal: \"BatteryLow\" is read from the sensor \"battery\": the world cannot set it");
  auto none = rover_world();
  none.erase("quantities");
  none["modules"][1].erase("changes");
  none["modules"][0].erase("changes");
  EXPECT_EQ(error([&](json& d) { d = none; d["modules"][1]["changes"] = {{"battery", 1}}; }),
            "modules[1].changes.battery: no quantity \"battery\" (the world has none)");

  const auto d = symbolic_domain_from_json(rover_world(), rover_network()).value();
  const auto written = to_json(d);
  EXPECT_EQ(written["quantities"], json::parse(R"([{"name": "battery", "initial": 0.25, "min": 0, "max": 1, "rate": -0.01}])"));
  EXPECT_EQ(written["modules"][1]["changes"], json({{"battery", 0.6}}));
  EXPECT_EQ(to_json(symbolic_domain_from_json(written, rover_network()).value()), written);
  EXPECT_FALSE(to_json(symbolic_domain_from_json(door_world(), door_network()).value()).contains("quantities"))
      << "a world without numbers reads as it always has";
}

// ---- the office domain ----

TEST(OfficeDomain, IsBuiltInWithItsNetworkAndBeforeLearningSanRlAchievesBothGoals) {
  EXPECT_EQ(builtin_symbolic_names(), (std::vector<std::string>{"office", "jobs"}));
  const auto office = builtin_symbolic_domain("office");
  ASSERT_TRUE(office);
  EXPECT_GE(office->network.modules.size(), 8u);
  EXPECT_GE(office->network.conditions.size(), 8u);
  EXPECT_EQ(std::string(builtin_network_json("office")), std::string(builtin_symbolic_network("office")));
  EXPECT_FALSE(builtin_symbolic_domain("kitchen"));

  auto net = std::make_shared<const agent::SpreadingNetwork>(office->network);
  SymbolicWorld world(*office);
  const auto binding = agent::WorldBinding::bind(office->network, world).value();
  for (auto kind : {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning}) {
    agent::Agent a(agent::make_learner(kind, net, {}, 11), 11);
    std::size_t wasted = 0, achieved = 0;
    for (int e = 0; e < 20; ++e) {
      const auto r = a.run_episode(world, binding, agent::EpisodeMode::test);  // Q = 0: before learning
      wasted += r.wasted_decisions;
      achieved += world.outcome() == "achieved";
      EXPECT_GE(r.reward, -1.0);
      EXPECT_LE(r.reward, 0.0);
    }
    if (kind == agent::LearnerKind::san_rl) {
      EXPECT_EQ(wasted, 0u) << "SAN-RL never chooses a module that cannot run";
      // Goal-directed before learning; a run of failed walks can still outlast the horizon.
      EXPECT_GE(achieved, 18u) << "mail delivered and trash collected before the horizon";
    } else {
      EXPECT_GT(wasted, 20u) << "Q-learning tries modules that cannot run";
    }
  }
}

}  // namespace
