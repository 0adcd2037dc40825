// Every rejection of a network file, a state or a priority, through `sanrl spread` as a user
// meets it: a message on stderr naming the offending path, nothing on stdout, exit 2.
#include <fstream>
#include <functional>
#include <ostream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::run_process;
using sanrl::test::TempDir;

// The paper's network, the file that is also the built-in "navigation".
json navigation() {
  std::ifstream in(SANRL_SOURCE_DIR "/examples/networks/navigation.json");
  EXPECT_TRUE(in) << "cannot read examples/networks/navigation.json";
  return json::parse(in);
}

struct Rejection {
  const char* name;
  std::function<void(json&)> edit;
  const char* message;  // must appear in stderr
};

void PrintTo(const Rejection& r, std::ostream* os) { *os << r.name; }

class NetworkRejection : public ::testing::TestWithParam<Rejection> {};

TEST_P(NetworkRejection, NamesThePathAndPrintsNothing) {
  TempDir dir;
  json doc = navigation();
  GetParam().edit(doc);
  const auto file = dir.write("net.json", doc.dump(2));
  const auto r = run_process({SANRL_CLI, "spread", "--network", file, "--state", "Enemy"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find(GetParam().message), std::string::npos) << "stderr: " << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << "the message names the file: " << r.err;
}

const Rejection k_rejections[] = {
    {"unknown_condition_in_pre", [](json& d) { d["modules"][1]["pre"][0] = "Enemi"; },
     R"(modules[1].pre[0]: unknown condition "Enemi")"},
    {"unknown_negated_condition", [](json& d) { d["modules"][0]["add"][0] = "!AtTargett"; },
     R"(modules[0].add[0]: unknown condition "AtTargett")"},
    {"unknown_condition_in_goal", [](json& d) { d["goals"][1]["literal"] = "!Foe"; },
     R"(goals[1].literal: unknown condition "Foe")"},
    {"unknown_top_level_key", [](json& d) { d["colour"] = "red"; }, "colour: unknown key"},
    {"unknown_module_key", [](json& d) { d["modules"][0]["prio"] = 1; }, "modules[0].prio: unknown key"},
    {"unknown_goal_key", [](json& d) { d["goals"][0]["weight"] = 1; }, "goals[0].weight: unknown key"},
    {"unknown_param", [](json& d) { d["params"]["gamma"] = 0.9; }, "params.gamma: unknown key"},
    {"duplicate_module", [](json& d) { d["modules"][1]["name"] = "GoToTarget"; },
     R"(modules[1].name: duplicate module name "GoToTarget")"},
    {"duplicate_condition", [](json& d) { d["conditions"][1] = "AtTarget"; },
     R"(conditions[1]: duplicate condition "AtTarget")"},
    {"duplicate_goal", [](json& d) { d["goals"][1]["name"] = "reach_target"; },
     R"(goals[1].name: duplicate goal name "reach_target")"},
    {"two_goals_one_literal", [](json& d) { d["goals"][1]["literal"] = "AtTarget"; },
     "goals[1].literal: the goal \"reach_target\" already has the literal"},
    {"literal_and_negation_in_pre", [](json& d) { d["modules"][1]["pre"].push_back("!Enemy"); },
     R"(modules[1].pre[1]: "!Enemy" contradicts "Enemy" in the same list)"},
    {"literal_and_negation_in_add", [](json& d) { d["modules"][0]["add"].push_back("!AtTarget"); },
     R"(modules[0].add[1]: "!AtTarget" contradicts "AtTarget" in the same list)"},
    {"literal_in_add_and_del", [](json& d) { d["modules"][1]["del"] = {"!Enemy"}; },
     R"(modules[1].del[0]: "!Enemy" is also in add)"},
    {"negative_priority", [](json& d) { d["goals"][0]["priority"] = -0.5; }, "goals[0].priority: must be >= 0"},
    {"huge_priority", [](json& d) { d["goals"][0]["priority"] = 1e307; }, "goals[0].priority: must be at most 1000000"},
    {"string_priority", [](json& d) { d["goals"][0]["priority"] = "high"; },
     "goals[0].priority: expected a number, got a string"},
    {"module_without_name", [](json& d) { d["modules"][0].erase("name"); }, "modules[0].name: missing required key"},
    {"module_with_empty_name", [](json& d) { d["modules"][0]["name"] = ""; }, "modules[0].name: invalid module name"},
    {"network_named_dot", [](json& d) { d["name"] = "."; }, "name: invalid network name \".\""},
    {"pre_not_a_list", [](json& d) { d["modules"][0]["pre"] = "!AtTarget"; },
     "modules[0].pre: expected an array, got a string"},
    {"literal_not_a_string", [](json& d) { d["modules"][0]["pre"][0] = 3; },
     "modules[0].pre[0]: expected a string, got a number"},
    {"no_modules", [](json& d) { d["modules"] = json::array(); }, "modules: a network needs at least one"},
    {"missing_goals", [](json& d) { d.erase("goals"); }, "goals: missing required key"},
    {"not_an_object", [](json& d) { d = json::array({1, 2}); }, "expected an object, got an array"},
    {"zero_theta", [](json& d) { d["params"]["theta"] = 0; }, "params.theta: must be > 0"},
    {"negative_delta", [](json& d) { d["params"]["delta"] = -1; }, "params.delta: must be >= 0"},
    {"huge_zeta", [](json& d) { d["params"]["zeta"] = 1e300; }, "params.zeta: must be at most 1000000"},
    {"theta_decay_one", [](json& d) { d["params"]["theta_decay"] = 1.0; }, "params.theta_decay: must be < 1"},
    {"param_not_a_number", [](json& d) { d["params"]["pi"] = true; }, "params.pi: expected a number, got a boolean"},
    {"executability_zero", [](json& d) { d["params"]["executability"] = 0; }, "params.executability: must be in (0, 1]"},
    {"executability_above_one", [](json& d) { d["params"]["executability"] = 1.5; },
     "params.executability: must be in (0, 1]"},
    // Continuous conditions (docs/algorithm.md §6).
    {"condition_a_number", [](json& d) { d["conditions"][1] = 3; },
     "conditions[1]: expected a condition name or an object with a sensor, got a number"},
    {"sensed_without_sensor", [](json& d) { d["conditions"][1] = {{"name", "Enemy"}}; },
     "conditions[1].sensor: missing required key"},
    {"sensed_without_name", [](json& d) { d["conditions"][1] = {{"sensor", "enemy_distance"}}; },
     "conditions[1].name: missing required key"},
    {"sensed_unknown_key", [](json& d) { d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"topic", "/x"}}; },
     "conditions[1].topic: unknown key"},
    {"sensor_name_invalid", [](json& d) { d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "enemy distance"}}; },
     R"(conditions[1].sensor: invalid sensor name "enemy distance")"},
    {"sensed_duplicate", [](json& d) { d["conditions"][1] = {{"name", "AtTarget"}, {"sensor", "s"}}; },
     R"(conditions[1].name: duplicate condition "AtTarget")"},
    {"activator_unknown_kind",
     [](json& d) { d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "sigmoid"}}}}; },
     R"(conditions[1].activator.kind: unknown activator "sigmoid" (expected boolean, threshold or ramp))"},
    {"activator_without_kind",
     [](json& d) { d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"at", 1}}}}; },
     "conditions[1].activator.kind: missing required key"},
    {"ramp_reversed",
     [](json& d) {
       d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "ramp"}, {"from", 8}, {"to", 3}}}};
     },
     "conditions[1].activator.to: must be above from"},
    {"ramp_empty",
     [](json& d) {
       d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "ramp"}, {"from", 3}, {"to", 3}}}};
     },
     "conditions[1].activator.to: must be above from"},
    {"ramp_too_wide",
     [](json& d) {
       d["conditions"][1] = {
           {"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "ramp"}, {"from", -1e308}, {"to", 1e308}}}};
     },
     "conditions[1].activator.to: too far from from"},
    {"ramp_without_to",
     [](json& d) { d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "ramp"}, {"from", 3}}}}; },
     "conditions[1].activator.to: missing required key"},
    {"ramp_bound_not_a_number",
     [](json& d) {
       d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "ramp"}, {"from", "3"}, {"to", 8}}}};
     },
     "conditions[1].activator.from: expected a number, got a string"},
    {"threshold_with_ramp_field",
     [](json& d) {
       d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "threshold"}, {"at", 1}, {"to", 2}}}};
     },
     "conditions[1].activator.to: not a field of a threshold activator"},
    {"inverse_not_a_boolean",
     [](json& d) {
       d["conditions"][1] = {{"name", "Enemy"}, {"sensor", "s"}, {"activator", {{"kind", "boolean"}, {"inverse", 1}}}};
     },
     "conditions[1].activator.inverse: expected true or false, got a number"},
};

INSTANTIATE_TEST_SUITE_P(Cli, NetworkRejection, ::testing::ValuesIn(k_rejections),
                         [](const auto& p) { return std::string(p.param.name); });

// Files that cannot be written with the JSON library above, because they are not JSON or
// hold numbers JSON has no value for.
struct RawRejection {
  const char* name;
  const char* text;
  const char* message;
};

void PrintTo(const RawRejection& r, std::ostream* os) { *os << r.name; }

class RawNetworkRejection : public ::testing::TestWithParam<RawRejection> {};

TEST_P(RawNetworkRejection, NamesTheProblem) {
  TempDir dir;
  const auto file = dir.write("net.json", GetParam().text);
  const auto r = run_process({SANRL_CLI, "spread", "--network", file, "--state", "Enemy"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find(GetParam().message), std::string::npos) << "stderr: " << r.err;
}

const RawRejection k_raw[] = {
    {"truncated", "{\"name\": \"navigation\",\n  \"conditions\": [", "not valid JSON (line 2"},
    {"yaml", "name: navigation\nconditions: [A]\n", "not valid JSON (line 1, column"},
    {"empty_file", "", "not valid JSON"},
    {"nan_priority",
     R"({"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"]}],
         "goals":[{"name":"g","literal":"A","priority":NaN}]})",
     "not valid JSON (line 2"},
    {"infinite_priority",
     R"({"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"]}],
         "goals":[{"name":"g","literal":"A","priority":1e999}]})",
     "goals[0].priority: not valid JSON (line 2, column"},
    {"infinite_param",
     R"({"name":"n","conditions":["A"],"modules":[{"name":"M","pre":[],"add":["A"]}],
         "goals":[],"params":{"phi":-1e999}})",
     "params.phi: not valid JSON (line 2"},
    {"infinite_activator_bound",
     R"({"name":"n","conditions":[{"name":"A","sensor":"s","activator":{"kind":"threshold","at":1e999}}],
         "modules":[{"name":"M","pre":[],"add":["A"]}],"goals":[]})",
     "conditions[0].activator.at: not valid JSON (line 1"},
    // Kept the last, the second list would make the first module's Enemy "unknown".
    {"key_twice",
     R"({"name":"n","conditions":["Enemy"],"modules":[{"name":"M","pre":["Enemy"],"add":["!Enemy"]}],
         "goals":[{"name":"g","literal":"!Enemy"}],"conditions":["X"]})",
     "conditions: duplicate key \"conditions\""},
};

INSTANTIATE_TEST_SUITE_P(Cli, RawNetworkRejection, ::testing::ValuesIn(k_raw),
                         [](const auto& p) { return std::string(p.param.name); });

// Bad command-line values name the option.
struct ArgumentRejection {
  const char* name;
  std::vector<std::string> args;
  const char* message;
};

void PrintTo(const ArgumentRejection& r, std::ostream* os) { *os << r.name; }

class ArgumentRejectionTest : public ::testing::TestWithParam<ArgumentRejection> {};

TEST_P(ArgumentRejectionTest, NamesTheOption) {
  std::vector<std::string> argv = {SANRL_CLI, "spread", "--network",
                                   SANRL_SOURCE_DIR "/examples/networks/navigation.json"};
  argv.insert(argv.end(), GetParam().args.begin(), GetParam().args.end());
  const auto r = run_process(argv);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find(GetParam().message), std::string::npos) << "stderr: " << r.err;
}

const ArgumentRejection k_arguments[] = {
    {"unknown_state_condition", {"--state", "Enemi"}, R"(--state: unknown condition "Enemi")"},
    {"contradictory_state", {"--state", "Enemy,!Enemy"}, R"(--state: "!Enemy" contradicts "Enemy")"},
    {"missing_state", {}, "'--state' is required"},
    {"unknown_goal", {"--state", "Enemy", "--priorities", "speed=2"}, R"(--priorities: unknown goal "speed")"},
    {"negative_priority", {"--state", "Enemy", "--priorities", "stay_safe=-1"},
     "--priorities: stay_safe: must be >= 0"},
    {"nan_priority", {"--state", "Enemy", "--priorities", "stay_safe=nan"},
     "--priorities: stay_safe: must be a finite number"},
    {"infinite_priority", {"--state", "Enemy", "--priorities", "reach_target=inf"},
     "--priorities: reach_target: must be a finite number"},
    {"huge_priority", {"--state", "Enemy", "--priorities", "reach_target=1e308,stay_safe=1e308"},
     "--priorities: reach_target: must be at most 1000000"},
    {"priority_not_a_number", {"--state", "Enemy", "--priorities", "stay_safe=high"},
     R"(--priorities: stay_safe: not a number: "high")"},
    {"priority_twice", {"--state", "Enemy", "--priorities", "reach_target=1,reach_target=2"},
     "--priorities: reach_target: given twice"},
    {"priority_without_value", {"--state", "Enemy", "--priorities", "stay_safe"},
     R"(--priorities: expected NAME=VALUE, got "stay_safe")"},
    {"zero_cycles", {"--state", "Enemy", "--cycles", "0"}, "--cycles: must be between 1 and 100000"},
    {"cycles_not_a_number", {"--state", "Enemy", "--cycles", "ten"}, "'--cycles' is invalid"},
    {"unknown_option", {"--state", "Enemy", "--epsilon", "0.5"}, "unrecognised option '--epsilon'"},
    {"negative_seed", {"--state", "Enemy", "--seed", "-5"},
     R"(--seed: expected an integer from 0 to 18446744073709551615, got "-5")"},
    {"seed_too_large", {"--state", "Enemy", "--seed", "18446744073709551616"}, "--seed: expected an integer"},
    {"stray_argument", {"--state", "Enemy", "extra"}, R"(unexpected argument "extra")"},
    {"truth_above_one", {"--state", "Enemy=1.5"}, R"(--state: "Enemy=1.5": a truth must be in [0, 1])"},
    {"truth_negative", {"--state", "Enemy=-0.1"}, R"(--state: "Enemy=-0.1": a truth must be in [0, 1])"},
    {"truth_nan", {"--state", "Enemy=nan"}, R"(--state: "Enemy=nan": a truth must be in [0, 1])"},
    {"truth_not_a_number", {"--state", "Enemy=near"}, R"(--state: "Enemy=near": not a number: "near")"},
    {"truth_of_a_negation", {"--state", "!Enemy=0.5"}, "a truth is given to a condition, not to its negation"},
    {"truth_contradicts", {"--state", "Enemy=0.5,Enemy"}, R"(--state: "Enemy" contradicts what is given before)"},
    {"truth_unknown_condition", {"--state", "Enemi=0.5"}, R"(--state: unknown condition "Enemi")"},
    {"reading_of_no_sensor", {"--state", "Enemy", "--readings", "health=0.5"},
     R"(--readings: no condition of the network reads the sensor "health")"},
    {"reading_without_sensor", {"--state", "Enemy", "--readings", "=3"}, R"(--readings: a reading without a sensor name: "=3")"},
};

INSTANTIATE_TEST_SUITE_P(Cli, ArgumentRejectionTest, ::testing::ValuesIn(k_arguments),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(Cli, MissingNetworkFileNamesTheOptionAndTheFile) {
  const auto r = run_process({SANRL_CLI, "spread", "--network", "/nonexistent/net.json", "--state", "Enemy"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(R"(--network: cannot read "/nonexistent/net.json")"), std::string::npos) << r.err;
}

TEST(Cli, ADirectoryIsNotANetworkFile) {
  TempDir dir;
  const auto r = run_process({SANRL_CLI, "spread", "--network", dir.path(), "--state", "Enemy"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--network: \"" + dir.path() + "\" is a directory, not a file"), std::string::npos) << r.err;
}

// Output that cannot be written (a full disk, a reader that went away) is a failure with a
// message, not a silent 0.
TEST(Cli, OutputThatCannotBeWrittenIsAFailure) {
  const std::string sanrl = SANRL_CLI;
  const std::string net = SANRL_SOURCE_DIR "/examples/networks/navigation.json";
  for (const std::string& command :
       {"'" + sanrl + "' spread --network '" + net + "' --state Enemy --cycles 3 >/dev/full",
        "'" + sanrl + "' evaluate --map paper --policy always-go --episodes 10 >/dev/full",
        "trap '' PIPE; '" + sanrl + "' spread --network '" + net + "' --state Enemy --cycles 100000 | head -c 1 >/dev/null; "
        "exit ${PIPESTATUS[0]}",
        "'" + sanrl + "' --help >/dev/full", "'" + sanrl + "' --version >/dev/full"}) {
    const auto r = run_process({"/bin/bash", "-c", command});
    EXPECT_EQ(r.exit_code, 1) << command << "\nstderr: " << r.err;
    EXPECT_NE(r.err.find("cannot write the output"), std::string::npos) << command << "\nstderr: " << r.err;
  }
}

// A count read as unsigned would take "-1" as 2^64 - 1 (and a wrapped "-18446744073709551615"
// as 1): every count is read signed and checked.
TEST(Cli, NegativeCountsAreRefused) {
  TempDir dir;
  const auto r = run_process({SANRL_CLI, "reproduce", "--runs", "1", "--policy-episodes", "-18446744073709551615", "--out",
                              dir.path() + "/out"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--policy-episodes"), std::string::npos) << r.err;
  const auto study = run_process({SANRL_CLI, "reproduce", "--study-episodes", "-1", "--out", dir.path() + "/out"});
  EXPECT_EQ(study.exit_code, 2) << study.err;
  EXPECT_NE(study.err.find("--study-episodes: must be between 1 and 100000"), std::string::npos) << study.err;
}

TEST(Cli, HelpAndVersionTakeNoArgument) {
  for (const char* flag : {"--help", "--version"}) {
    const auto r = run_process({SANRL_CLI, flag, "extra"});
    EXPECT_EQ(r.exit_code, 2) << flag;
    EXPECT_NE(r.err.find(R"(unexpected argument "extra")"), std::string::npos) << r.err;
  }
}

TEST(Cli, UnknownCommandIsRejected) {
  const auto r = run_process({SANRL_CLI, "sprad"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(R"(unknown command "sprad")"), std::string::npos) << r.err;
}

TEST(Cli, HelpAndVersion) {
  const auto help = run_process({SANRL_CLI, "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("spread"), std::string::npos);
  const auto spread_help = run_process({SANRL_CLI, "spread", "--help"});
  EXPECT_EQ(spread_help.exit_code, 0);
  EXPECT_NE(spread_help.out.find("--priorities"), std::string::npos);
  const auto version = run_process({SANRL_CLI, "--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.out.rfind("sanrl ", 0), 0U) << version.out;
}

}  // namespace
