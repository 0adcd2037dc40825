// `sanrl spread` against activations computed by hand from docs/algorithm.md §2.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::run_process;

constexpr double k_tolerance = 1e-9;
const std::string k_navigation = SANRL_SOURCE_DIR "/examples/networks/navigation.json";
const std::string k_four_modules = SANRL_SOURCE_DIR "/tests/data/four_modules.json";
const std::string k_continuous = SANRL_SOURCE_DIR "/examples/networks/navigation-continuous.json";

// "c" + std::to_string(i), appended: GCC 12 warns falsely (-Wrestrict) on the operator+.
std::string numbered(const char* prefix, std::size_t i) {
  std::string name(prefix);
  name += std::to_string(i);
  return name;
}

// "A,!B" over the network file's conditions as truths: "A=1,B=0,C=0", every condition named.
std::string as_truths(const std::string& network_file, const std::string& literals) {
  std::ifstream in(network_file);
  const auto doc = json::parse(in);
  std::set<std::string> listed;
  std::string item;
  for (std::istringstream items(literals); std::getline(items, item, ',');)
    if (!item.empty() && item[0] != '!') listed.insert(item);
  std::string out;
  for (const auto& c : doc.at("conditions")) {
    const auto name = c.is_string() ? c.get<std::string>() : c.at("name").get<std::string>();
    if (!out.empty()) out += ',';
    out += name;
    out += listed.count(name) ? "=1" : "=0";
  }
  return out;
}

// Runs `sanrl spread`; a --state of literals is run both ways, as literals (the boolean
// spreading) and as truths of 0 and 1 (the truth-valued one, docs/algorithm.md §6), and the two
// reports must be the same bytes.
json spread(std::vector<std::string> args) {
  args.insert(args.begin(), {SANRL_CLI, "spread"});
  const auto r = run_process(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  auto state = std::find(args.begin(), args.end(), "--state");
  auto network = std::find(args.begin(), args.end(), "--network");
  if (state + 1 < args.end() && network + 1 < args.end() && state[1].find('=') == std::string::npos) {
    auto truths = args;
    truths[static_cast<std::size_t>(state - args.begin()) + 1] = as_truths(network[1], state[1]);
    const auto t = run_process(truths);
    EXPECT_EQ(t.exit_code, 0) << t.err;
    EXPECT_EQ(t.out, r.out) << "--state " << state[1] << " and --state " << truths[static_cast<std::size_t>(state - args.begin()) + 1]
                            << " differ";
  }
  return json::parse(r.out);
}

struct ExpectedCycle {
  std::vector<double> activation;  // in module order
  double theta;
  const char* selected;  // nullptr: none
};

void expect_cycles(const json& report, const std::vector<std::string>& modules,
                   const std::vector<ExpectedCycle>& expected) {
  const auto& cycles = report.at("cycles");
  ASSERT_EQ(cycles.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    SCOPED_TRACE("cycle " + std::to_string(k + 1));
    const auto& c = cycles[k];
    ASSERT_EQ(c.at("activation").size(), modules.size());
    for (std::size_t x = 0; x < modules.size(); ++x)
      EXPECT_NEAR(c.at("activation").at(modules[x]).get<double>(), expected[k].activation[x], k_tolerance)
          << modules[x];
    EXPECT_NEAR(c.at("theta").get<double>(), expected[k].theta, k_tolerance);
    if (expected[k].selected) {
      EXPECT_EQ(c.at("selected"), expected[k].selected);
    } else {
      EXPECT_TRUE(c.at("selected").is_null()) << c.at("selected");
    }
  }
}

// Navigation in {Enemy}, equal priorities: each module gets φ = 20 from its one true
// precondition and ζ = 70 from its one unachieved goal; no links are active (neither
// module's effects touch the other's preconditions), so both sit at π = 20 while θ falls
// 45 · 0.9^k; at cycle 9 θ = 19.37 and the tie is broken by the seeded RNG.
TEST(Spread, NavigationAtEqualPrioritiesIsATieUntilTheThresholdFalls) {
  const auto report = spread({"--network", k_navigation, "--state", "Enemy", "--cycles", "10"});
  const auto& cycles = report.at("cycles");
  ASSERT_EQ(cycles.size(), 10U);
  double theta = 45;
  for (std::size_t k = 0; k < 9; ++k) {
    EXPECT_NEAR(cycles[k]["activation"]["GoToTarget"].get<double>(), 20, k_tolerance);
    EXPECT_NEAR(cycles[k]["activation"]["Hide"].get<double>(), 20, k_tolerance);
    EXPECT_NEAR(cycles[k]["theta"].get<double>(), theta, k_tolerance);
    if (k < 8) {
      EXPECT_TRUE(cycles[k]["selected"].is_null());
    }
    theta *= 0.9;
  }
  const std::string winner = cycles[8]["selected"].get<std::string>();
  const std::string loser = winner == "Hide" ? "GoToTarget" : "Hide";
  // The winner restarts from 0: (0 + 90) and (20 + 90) scaled to mean 20 give 18 and 22,
  // checked against the reset threshold.
  EXPECT_NEAR(cycles[9]["activation"][winner].get<double>(), 18, k_tolerance);
  EXPECT_NEAR(cycles[9]["activation"][loser].get<double>(), 22, k_tolerance);
  EXPECT_NEAR(cycles[9]["theta"].get<double>(), 45, k_tolerance);
}

// The tie of cycle 9 above, under sixteen seeds: each seed repeats its whole report, and the
// seeds do not all break the tie the same way (a tie-break that ignored the seed would, and
// one that ignored it for a clock or a device would not repeat).
TEST(Spread, TieBreakIsSeeded) {
  std::set<std::string> winners;
  for (int seed = 0; seed < 16; ++seed) {
    const std::vector<std::string> args = {"--network", k_navigation, "--state", "Enemy", "--cycles", "12",
                                           "--seed", std::to_string(seed)};
    const auto a = spread(args), b = spread(args);
    EXPECT_EQ(a, b) << "seed " << seed;
    const auto& tie = a.at("cycles").at(8);
    ASSERT_TRUE(tie.at("selected").is_string()) << "seed " << seed << ": " << tie;
    winners.insert(tie.at("selected").get<std::string>());
  }
  EXPECT_EQ(winners, (std::set<std::string>{"GoToTarget", "Hide"})) << "every seed broke the tie the same way";
}

// Raising reach_target by 0.1 gives GoToTarget 77 against Hide's 70: from rest
// 97/187·40 and 90/187·40, and GoToTarget wins when θ first falls below it.
TEST(Spread, RaisingTheTargetPriorityMakesGoToTargetWin) {
  const auto report = spread({"--network", k_navigation, "--state", "Enemy", "--priorities", "reach_target=1.1",
                              "--cycles", "9"});
  const auto& c = report.at("cycles");
  EXPECT_NEAR(c[0]["activation"]["GoToTarget"].get<double>(), 97.0 / 187.0 * 40.0, k_tolerance);
  EXPECT_NEAR(c[0]["activation"]["Hide"].get<double>(), 90.0 / 187.0 * 40.0, k_tolerance);
  // Cycle 2: (a + 97) and (b + 90), rescaled.
  const double a1 = 97.0 / 187.0 * 40.0, b1 = 90.0 / 187.0 * 40.0;
  const double a2 = (a1 + 97) * 40 / (a1 + 97 + b1 + 90), b2 = (b1 + 90) * 40 / (a1 + 97 + b1 + 90);
  EXPECT_NEAR(c[1]["activation"]["GoToTarget"].get<double>(), a2, k_tolerance);
  EXPECT_NEAR(c[1]["activation"]["Hide"].get<double>(), b2, k_tolerance);
  EXPECT_EQ(c[8]["selected"], "GoToTarget");
  const auto safe = spread({"--network", k_navigation, "--state", "Enemy", "--priorities", "stay_safe=1.1",
                            "--cycles", "9"});
  EXPECT_EQ(safe.at("cycles")[8]["selected"], "Hide");
}

// With only GoToTarget executable ({} : no enemy) Hide still receives its goal's 70 but is
// never selected; GoToTarget is, once θ falls to its activation.
TEST(Spread, NonExecutableModuleIsNeverSelected) {
  const auto report = spread({"--network", k_navigation, "--state", "", "--cycles", "60"});
  int selections = 0;
  for (const auto& c : report.at("cycles")) {
    if (c["selected"].is_null()) continue;
    EXPECT_EQ(c["selected"], "GoToTarget");
    ++selections;
  }
  EXPECT_GT(selections, 3);
}

// The four-module network (tests/data/four_modules.json), completed:
//   Fetch   c={A}  a={B}      d={!B}       Deliver c={B}  a={C,!A} d={A,!C}
//   Guard   c={!D} a={D}      d={!D}       Block   c={!B} a={C,!A} d={A,!C}
// goals C (1.5) and D (0.5) unachieved, A (1.0) protected. Links: Fetch->Deliver successor
// via B (and its predecessor Deliver->Fetch); conflictors Fetch->Deliver via A, and
// Fetch<->Block both ways (A and !B); Guard deletes only its own precondition.
// The expected values come from tests/reference/spread_reference.py, a plain-loop, exact
// (Fraction) reading of docs/algorithm.md written without the engine's code.
//
// Cycle 1 in {A}, by hand: φ gives Fetch 20, Guard 20, Block 20, Deliver 0 (B false);
// goals give Deliver 1.5·70/2/2 = 105/4, Block 105/4, Guard 0.5·70 = 35; the protected A is
// taken from Deliver and Block, 1·50/2/2 = 25/2 each; links carry nothing from rest.
// Sum 245/2 scaled to 80: Fetch 640/49, Deliver 440/49, Guard 1760/49, Block 1080/49.
// Cycle 2 then exercises every link: Deliver -> Fetch backward 440/49, Fetch -> Deliver
// forward (640/49)(2/7), Fetch takes (640/49)(5/7)/4 from Deliver, and in the mutual
// Fetch<->Block conflict only the stronger Block inhibits, taking all of Fetch's 640/49.
const std::vector<std::string> k_four = {"Fetch", "Deliver", "Guard", "Block"};

TEST(Spread, FourModulesInStateA) {
  expect_cycles(spread({"--network", k_four_modules, "--state", "A", "--cycles", "12"}), k_four,
                {
                    {{640.0 / 49, 440.0 / 49, 1760.0 / 49, 1080.0 / 49}, 45.0, nullptr},
                    {{11.602407441181835, 9.660404887835126, 36.4005106693416, 22.336677001641437}, 40.5, nullptr},
                    {{11.758272099111096, 9.773393084618684, 36.23389763261817, 22.234437183652055}, 36.45, nullptr},
                    {{11.804595237247845, 9.826079873628272, 36.17253936790776, 22.196785521216125}, 32.805, "Guard"},
                    {{14.407540280592839, 11.999420065122697, 26.567846622487128, 27.025193031797336}, 45.0, nullptr},
                    {{12.695944098366823, 10.828680080303332, 32.3624871586961, 24.112888662633743}, 40.5, nullptr},
                    {{12.209800412132317, 10.273210571907935, 34.600201141814715, 22.916787874145033}, 36.45, nullptr},
                    {{11.997015969699863, 10.038619831257357, 35.507797940141785, 22.456566258900992}, 32.805, "Guard"},
                    {{14.448660043017018, 12.060670963125608, 26.45515362656635, 27.035515367291026}, 45.0, nullptr},
                    {{12.718698000139943, 10.85340894823036, 32.31384336038552, 24.114049691244176}, 40.5, nullptr},
                    {{12.219327409640403, 10.283745401010211, 34.58018014167611, 22.916747047673272}, 36.45, nullptr},
                    {{12.00107023572235, 10.043098287124659, 35.499507058101656, 22.456324419051334}, 32.805, "Guard"},
                });
}

// {A, B}: Deliver is executable and Block is not; the B links are inactive (B holds) and
// Fetch inhibits both Deliver and Block one way.
TEST(Spread, FourModulesInStateAB) {
  expect_cycles(spread({"--network", k_four_modules, "--state", "A,B", "--cycles", "12"}), k_four,
                {
                    {{13.061224489795919, 22.040816326530614, 35.91836734693877, 8.979591836734693}, 45.0, nullptr},
                    {{13.369192793722139, 21.61735990863206, 36.76528018273588, 8.248167114909922}, 40.5, nullptr},
                    {{13.50123419524368, 21.435802981539943, 37.12839403692011, 7.934568786296263}, 36.45, "Guard"},
                    {{16.693261491729096, 26.29708122551122, 27.40583754897756, 9.603819733782125}, 45.0, nullptr},
                    {{14.935834869890085, 23.228528455777266, 33.54294308844547, 8.29269358588718}, 40.5, nullptr},
                    {{14.175212783483317, 22.036853227796975, 35.92629354440605, 7.8616404443136565}, 36.45, nullptr},
                    {{13.84751161764034, 21.57871153309021, 36.84257693381958, 7.731199915449871}, 32.805, "Guard"},
                    {{16.848790988251604, 26.31090647338935, 27.3781870532213, 9.462115485137744}, 45.0, nullptr},
                    {{15.003382790334092, 23.229416206256563, 33.541167587486875, 8.226033415922473}, 40.5, nullptr},
                    {{14.204358325001595, 22.035015323233612, 35.929969353532776, 7.830656998232016}, 36.45, nullptr},
                    {{13.860051865794007, 21.576995548052498, 36.846008903895004, 7.716943682258492}, 32.805, "Guard"},
                    {{16.855863025039188, 26.31023262971284, 27.37953474057432, 9.454369604673651}, 45.0, nullptr},
                });
}

// Other priorities: protecting A (3.0) outweighs delivering C (0.2), so Deliver and Block
// are clamped at 0 (0 + 7/2 − 75/2 < 0) and Guard wins every cycle at θ = 45.
TEST(Spread, FourModulesWithProtectionOutweighingTheGoal) {
  expect_cycles(spread({"--network", k_four_modules, "--state", "A", "--priorities", "deliver=0.2,guard=2,keep_a=3",
                        "--cycles", "12"}),
                k_four,
                {
                    {{8.88888888888889, 0.0, 71.11111111111111, 0.0}, 45.0, "Guard"},
                    {{12.235294117647058, 0.0, 67.76470588235294, 0.0}, 45.0, "Guard"},
                    {{13.414932680538556, 0.0, 66.58506731946144, 0.0}, 45.0, "Guard"},
                    {{13.821035311985824, 0.0, 66.17896468801418, 0.0}, 45.0, "Guard"},
                    {{13.95969648291084, 0.0, 66.04030351708916, 0.0}, 45.0, "Guard"},
                    {{14.006908486125793, 0.0, 65.9930915138742, 0.0}, 45.0, "Guard"},
                    {{14.022968048504422, 0.0, 65.97703195149558, 0.0}, 45.0, "Guard"},
                    {{14.028429063098926, 0.0, 65.97157093690107, 0.0}, 45.0, "Guard"},
                    {{14.030285861679673, 0.0, 65.96971413832033, 0.0}, 45.0, "Guard"},
                    {{14.030917167617508, 0.0, 65.9690828323825, 0.0}, 45.0, "Guard"},
                    {{14.03113180698691, 0.0, 65.9688681930131, 0.0}, 45.0, "Guard"},
                    {{14.031204782473562, 0.0, 65.96879521752643, 0.0}, 45.0, "Guard"},
                });
}

TEST(Spread, ThresholdFallsByTheDecayAndResetsAfterASelection) {
  const auto report = spread({"--network", k_four_modules, "--state", "A", "--cycles", "40"});
  const auto& cycles = report.at("cycles");
  for (std::size_t k = 0; k + 1 < cycles.size(); ++k) {
    const double theta = cycles[k]["theta"].get<double>();
    const double next = cycles[k + 1]["theta"].get<double>();
    if (cycles[k]["selected"].is_null()) {
      EXPECT_NEAR(next, 0.9 * theta, k_tolerance) << "cycle " << k + 1;
    } else {
      EXPECT_NEAR(next, 45, k_tolerance) << "cycle " << k + 1;
      EXPECT_GE(cycles[k]["activation"][cycles[k]["selected"].get<std::string>()].get<double>(), theta);
    }
  }
}

// A chain of 2,000 modules (the output is written a cycle at a time, and each cycle's
// activations are appended rather than looked up by name): every module, in network order,
// once per cycle, and the mean activation π.
TEST(Spread, LargeChainListsEveryModuleInNetworkOrder) {
  constexpr std::size_t n = 2000;
  nlohmann::json doc = {{"name", "chain"}, {"conditions", json::array()}, {"modules", json::array()}};
  for (std::size_t i = 0; i <= n; ++i) doc["conditions"].push_back(numbered("c", i));
  for (std::size_t i = 0; i < n; ++i)
    doc["modules"].push_back({{"name", numbered("m", i)},
                              {"pre", {numbered("c", i)}},
                              {"add", {numbered("c", i + 1)}},
                              {"del", {numbered("c", i)}}});
  doc["goals"] = {{{"name", "end"}, {"literal", numbered("c", n)}}};
  const auto path = std::filesystem::path(testing::TempDir()) / "spread_chain.json";
  std::ofstream(path) << doc.dump();

  const auto r = run_process({SANRL_CLI, "spread", "--network", path.string(), "--state", "c0", "--cycles", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_FALSE(r.out.empty());
  EXPECT_EQ(r.out.back(), '\n');
  const auto report = nlohmann::ordered_json::parse(r.out);
  ASSERT_EQ(report.at("cycles").size(), 3U);
  for (const auto& cycle : report.at("cycles")) {
    const auto& activation = cycle.at("activation");
    ASSERT_EQ(activation.size(), n);
    std::size_t i = 0;
    double sum = 0;
    for (const auto& [name, value] : activation.items()) {
      EXPECT_EQ(name, numbered("m", i++));
      sum += value.get<double>();
    }
    EXPECT_NEAR(sum, 20.0 * n, 1e-6);
  }
  std::filesystem::remove(path);
}

// Truth values (docs/algorithm.md §6), by hand. Navigation with Enemy 0.6 (so !Enemy 0.4):
// GoToTarget gets φ·1 = 20 from !AtTarget and ζ·(1 − 0) = 70 from reach_target, 90; Hide gets
// φ·0.6 = 12 from Enemy and ζ·(1 − 0.4) = 42 from stay_safe, 54; nothing deletes !Enemy, so
// nothing is taken. Scaled to mean 20: 90/144·40 = 25 and 54/144·40 = 15, and no link is active
// (neither module touches the other's preconditions), so every cycle repeats them while θ falls;
// at cycle 7 θ = 45·0.9⁶ = 23.9 < 25 and GoToTarget is chosen.
TEST(Spread, TruthValuesWeighTheStateAndTheGoals) {
  const auto report = spread({"--network", k_navigation, "--state", "Enemy=0.6", "--cycles", "7"});
  const auto& c = report.at("cycles");
  for (std::size_t k = 0; k < 7; ++k) {
    EXPECT_NEAR(c[k]["activation"]["GoToTarget"].get<double>(), 25, k_tolerance);
    EXPECT_NEAR(c[k]["activation"]["Hide"].get<double>(), 15, k_tolerance);
  }
  EXPECT_TRUE(c[5]["selected"].is_null());
  EXPECT_EQ(c[6]["selected"], "GoToTarget");
}

// Executability is the product of the preconditions' truths, against params.executability
// (0.5): at Enemy 0.4, Hide is below it and never chosen, whatever its activation; at 0.5 it
// reaches it. With stay_safe at 3, Hide is the stronger: 20·0.4 + 3·70·0.6 = 134 against 90.
TEST(Spread, AModuleRunsOnlyAboveTheExecutabilityThreshold) {
  for (const auto& [truth, executable] : {std::pair{"0.4", false}, std::pair{"0.5", true}}) {
    SCOPED_TRACE(std::string("Enemy=") + truth);
    const auto report = spread({"--network", k_navigation, "--state", std::string("Enemy=") + truth, "--priorities",
                                "stay_safe=3", "--cycles", "30"});
    std::set<std::string> chosen;
    for (const auto& c : report.at("cycles"))
      if (!c["selected"].is_null()) chosen.insert(c["selected"].get<std::string>());
    EXPECT_EQ(chosen.count("Hide") == 1, executable);
    EXPECT_NE(report["cycles"][0]["activation"]["Hide"].get<double>(),
              report["cycles"][0]["activation"]["GoToTarget"].get<double>());
  }
}

// Readings go through each condition's activator: enemy_distance 5.5 on the ramp 3..8,
// inverted, is EnemyNear 0.5; health 0.75 on 0.3..0.9, inverted, is HealthLow 0.25. The same
// truths given directly give the same report, byte for byte.
TEST(Spread, ReadingsAreTruthsThroughTheActivators) {
  const auto by_readings = run_process({SANRL_CLI, "spread", "--network", k_continuous, "--state", "Enemy",
                                        "--readings", "enemy_distance=5.5,health=0.75", "--cycles", "5"});
  ASSERT_EQ(by_readings.exit_code, 0) << by_readings.err;
  const auto by_truths = run_process({SANRL_CLI, "spread", "--network", k_continuous, "--state",
                                      "Enemy,EnemyNear=0.5,HealthLow=0.25", "--cycles", "5"});
  ASSERT_EQ(by_truths.exit_code, 0) << by_truths.err;
  EXPECT_EQ(by_readings.out, by_truths.out);
  // A condition given a truth and a reading both: which was meant?
  const auto both = run_process({SANRL_CLI, "spread", "--network", k_continuous, "--state", "Enemy,EnemyNear=0.2",
                                 "--readings", "enemy_distance=5.5"});
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_EQ(both.out, "");
  EXPECT_NE(both.err.find(R"(--readings: the condition "EnemyNear" reads "enemy_distance" and is given a truth too)"),
            std::string::npos)
      << both.err;
}

// navigation-continuous spreads as the paper's network whatever its sensed truths: neither is a
// precondition, an effect or a goal, so {Enemy} at 1:1 is the same tie, byte for byte.
TEST(Spread, TheContinuousNavigationNetworkSpreadsAsThePapers) {
  const auto paper = run_process({SANRL_CLI, "spread", "--network", k_navigation, "--state", "Enemy", "--cycles", "12"});
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  for (const char* readings : {"enemy_distance=20,health=1", "enemy_distance=5,health=0.4", "enemy_distance=1,health=0"}) {
    SCOPED_TRACE(readings);
    const auto continuous = run_process(
        {SANRL_CLI, "spread", "--network", k_continuous, "--state", "Enemy", "--readings", readings, "--cycles", "12"});
    ASSERT_EQ(continuous.exit_code, 0) << continuous.err;
    EXPECT_EQ(continuous.out, paper.out);
  }
}

// The paper's network with Enemy sensed from enemy_distance (the inverse ramp 3..8): a reading
// is the truth its activator gives, so 2 m is --state Enemy, 5.5 m is Enemy=0.5 and 20 m is no
// enemy, each the same bytes as the plain network given that state.
TEST(Spread, ASensedConditionSpreadsAsItsTruth) {
  std::ifstream in(k_navigation);
  auto doc = json::parse(in);
  doc["conditions"][1] = {{"name", "Enemy"},
                          {"sensor", "enemy_distance"},
                          {"activator", {{"kind", "ramp"}, {"from", 3}, {"to", 8}, {"inverse", true}}}};
  const auto path = std::filesystem::path(testing::TempDir()) / "spread_sensed.json";
  std::ofstream(path) << doc.dump();
  for (const auto& [reading, state] : {std::pair{"2", "Enemy"}, std::pair{"5.5", "Enemy=0.5"}, std::pair{"20", ""}}) {
    SCOPED_TRACE(std::string("enemy_distance=") + reading);
    const auto sensed = run_process({SANRL_CLI, "spread", "--network", path.string(), "--state", "", "--readings",
                                     std::string("enemy_distance=") + reading, "--cycles", "12"});
    ASSERT_EQ(sensed.exit_code, 0) << sensed.err;
    const auto plain = run_process({SANRL_CLI, "spread", "--network", k_navigation, "--state", state, "--cycles", "12"});
    ASSERT_EQ(plain.exit_code, 0) << plain.err;
    EXPECT_EQ(sensed.out, plain.out);
  }
  std::filesystem::remove(path);
}

}  // namespace
