// The network designer's tools through a real sanrld: POST /v1/networks/validate, spread and
// policy, and PUT /v1/networks/{name}. spread must give `sanrl spread`'s bytes for the same
// inputs; validate must answer as POST /v1/networks does, storing nothing.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <future>
#include <thread>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::run_process;
using sanrl::test::TempDir;
using namespace std::chrono_literals;

json read_json(const std::string& path) {
  std::ifstream in(path);
  return json::parse(in);
}

const std::string k_examples = std::string(SANRL_SOURCE_DIR) + "/examples/networks/";

// The error of an answer: {"code", "message", "path"}.
json error_of(const sanrl::test::HttpResult& r) { return json::parse(r.body).at("error"); }

TEST(Designer, SpreadAnswersWithTheCommandLinesBytes) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  // The paper's tie in {Enemy} at 1:1, the flip at reach_target 1.1, and a truth-valued state.
  struct Case {
    json network;  // a name or a document
    std::string file, state, priorities;
    int cycles;
    int seed;
  };
  const auto continuous = read_json(k_examples + "navigation-continuous.json");
  auto office = read_json(k_examples + "office.json");
  office["name"] = "my-office";  // a document need not be stored, nor named as any stored one
  const std::vector<Case> cases = {
      {"navigation", k_examples + "navigation.json", "Enemy", "", 12, 0},
      {"navigation", k_examples + "navigation.json", "Enemy", "reach_target=1.1", 12, 3},
      {"navigation", k_examples + "navigation.json", "AtTarget,!Enemy", "stay_safe=2.5", 4, 1},
      {continuous, k_examples + "navigation-continuous.json", "Enemy,EnemyNear=0.7,HealthLow=0.25", "", 20, 5},
      {office, k_examples + "office.json", "MailWaiting,AtOffice", "collect_trash=0.5", 30, 9},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file + " " + c.state + " " + c.priorities);
    std::vector<std::string> argv = {SANRL_CLI, "spread", "--network", c.file, "--state", c.state,
                                     "--cycles", std::to_string(c.cycles), "--seed", std::to_string(c.seed)};
    json body = {{"network", c.network}, {"cycles", c.cycles}, {"seed", c.seed}, {"state", json::array()}};
    std::size_t start = 0;
    while (start < c.state.size()) {
      const auto comma = std::min(c.state.find(',', start), c.state.size());
      body["state"].push_back(c.state.substr(start, comma - start));
      start = comma + 1;
    }
    if (!c.priorities.empty()) {
      argv.insert(argv.end(), {"--priorities", c.priorities});
      const auto eq = c.priorities.find('=');
      body["priorities"] = {{c.priorities.substr(0, eq), std::stod(c.priorities.substr(eq + 1))}};
    }
    const auto cli = run_process(argv);
    ASSERT_EQ(cli.exit_code, 0) << cli.err;
    const auto api = d.post("/v1/networks/spread", body);
    ASSERT_EQ(api.status, 200) << api.body;
    EXPECT_EQ(api.body, cli.out);
  }
  // Everything but the network is optional: no state, the network's priorities, 10 cycles, seed 0.
  const auto defaults = d.post("/v1/networks/spread", {{"network", "navigation"}});
  ASSERT_EQ(defaults.status, 200) << defaults.body;
  EXPECT_EQ(defaults.body, run_process({SANRL_CLI, "spread", "--network", "navigation", "--state", ""}).out);
  EXPECT_EQ(defaults.json()["cycles"].size(), 10U);
  // The tie and the flip, as the designer shows them: equal activations at 1:1, GoToTarget ahead at 1.1.
  const auto tie = d.post("/v1/networks/spread", {{"network", "navigation"}, {"state", {"Enemy"}}}).json();
  EXPECT_DOUBLE_EQ(tie["cycles"][0]["activation"]["GoToTarget"].get<double>(),
                   tie["cycles"][0]["activation"]["Hide"].get<double>());
  const auto flip = d.post("/v1/networks/spread", {{"network", "navigation"}, {"state", {"Enemy"}},
                                                  {"priorities", {{"reach_target", 1.1}}}, {"cycles", 20}})
                        .json();
  EXPECT_GT(flip["cycles"][0]["activation"]["GoToTarget"].get<double>(),
            flip["cycles"][0]["activation"]["Hide"].get<double>());
}

TEST(Designer, ValidateAnswersAsCreatingWouldAndStoresNothing) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto before = d.get("/v1/networks").json();
  auto good = read_json(k_examples + "navigation.json");
  good["name"] = "draft";
  const auto ok = d.post("/v1/networks/validate", good);
  ASSERT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(ok.json()["valid"], true);
  // The network as it would be stored: the same document POST /v1/networks answers with.
  const auto stored_form = ok.json()["network"];
  EXPECT_EQ(stored_form["params"]["theta_decay"], 0.9);
  EXPECT_EQ(stored_form["modules"][1]["add"], (json{"!Enemy"}));
  auto bad = good;
  bad["modules"][1]["pre"][0] = "Enemi";
  const auto refused = d.post("/v1/networks/validate", bad);
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(error_of(refused)["path"], "modules[1].pre[0]");
  EXPECT_EQ(error_of(refused)["message"].get<std::string>().rfind("modules[1].pre[0]: ", 0), 0U) << refused.body;
  EXPECT_NE(refused.body.find("Enemi"), std::string::npos);
  // The same answer as creating it, byte for byte.
  EXPECT_EQ(d.post("/v1/networks", bad).body, refused.body);
  // The routes' own names are taken, wherever the network would go.
  for (const char* reserved : {"validate", "spread", "policy"}) {
    auto named = good;
    named["name"] = reserved;
    for (const char* target : {"/v1/networks/validate", "/v1/networks"}) {
      const auto r = d.post(target, named);
      EXPECT_EQ(r.status, 422) << target << " " << r.body;
      EXPECT_EQ(error_of(r)["path"], "name") << r.body;
      EXPECT_NE(error_of(r)["message"].get<std::string>().find("reserved"), std::string::npos) << r.body;
    }
  }
  EXPECT_EQ(d.request("POST", "/v1/networks/validate", "{", {{"Content-Type", "application/json"}}).status, 400);
  EXPECT_EQ(d.request("POST", "/v1/networks/validate", "{}", {{"Content-Type", "text/plain"}}).status, 415);
  EXPECT_EQ(d.post("/v1/networks/validate", json::array()).status, 422);
  EXPECT_EQ(d.request("DELETE", "/v1/networks/validate").status, 405);
  EXPECT_EQ(d.request("DELETE", "/v1/networks/validate").headers.at("Allow"), "GET, POST");
  EXPECT_EQ(d.get("/v1/networks").json(), before) << "validating stores nothing";
  EXPECT_EQ(d.get("/v1/networks/draft").status, 404);
  // What validate answered is what creating stores.
  const auto created = d.post("/v1/networks", good);
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.json()["network"], stored_form);
}

TEST(Designer, BadSpreadAndPolicyBodiesNameTheField) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  auto invalid_doc = read_json(k_examples + "navigation.json");
  invalid_doc["goals"][0]["literal"] = "Nowhere";
  struct Case {
    json body;
    int status;
    std::string path;
  };
  const std::vector<Case> cases = {
      {json::object(), 400, "network"},
      {{{"network", 5}}, 400, "network"},
      {{{"network", "nowhere"}}, 404, "network"},
      {{{"network", invalid_doc}}, 422, "network.goals[0].literal"},
      {{{"network", "navigation"}, {"state", "Enemy"}}, 400, "state"},
      {{{"network", "navigation"}, {"state", {"AtTarget", "Enemi"}}}, 400, "state[1]"},
      {{{"network", "navigation"}, {"state", {"AtTarget", 3}}}, 400, "state[1]"},
      {{{"network", "navigation"}, {"state", {"AtTarget,Enemy"}}}, 400, "state[0]"},
      {{{"network", "navigation"}, {"priorities", {{"reach", 1}}}}, 400, "priorities.reach"},
      {{{"network", "navigation"}, {"priorities", {{"stay_safe", "high"}}}}, 400, "priorities.stay_safe"},
      {{{"network", "navigation"}, {"priorities", {{"stay_safe", -1}}}}, 400, "priorities.stay_safe"},
      {{{"network", "navigation"}, {"priorities", 2}}, 400, "priorities"},
      {{{"network", "navigation"}, {"cycles", 0}}, 400, "cycles"},
      {{{"network", "navigation"}, {"cycles", 10001}}, 400, "cycles"},
      {{{"network", "navigation"}, {"cycles", 2.5}}, 400, "cycles"},
      {{{"network", "navigation"}, {"seed", -1}}, 400, "seed"},
      {{{"network", "navigation"}, {"seed", "x"}}, 400, "seed"},
      {{{"network", "navigation"}, {"steps", 3}}, 400, "steps"},
      {{{"network", "navigation"}, {"state", {"Enemy", "!Enemy"}}}, 400, "state[1]"},
      {{{"network", "navigation"}, {"state", {"Enemy=0.5", "!Enemy"}}}, 400, "state[1]"},
      {{{"network", "navigation"}, {"state", {"Enemy", " "}}}, 400, "state[1]"},
  };
  for (const auto& c : cases) {
    const auto r = d.post("/v1/networks/spread", c.body);
    EXPECT_EQ(r.status, c.status) << c.body.dump() << " " << r.body;
    EXPECT_EQ(error_of(r).value("path", ""), c.path) << c.body.dump() << " " << r.body;
    // The policy at rest takes no state and no cycles, and checks the rest the same way.
    const bool policy_field = !c.body.contains("state") && !c.body.contains("cycles");
    const auto p = d.post("/v1/networks/policy", c.body);
    if (policy_field) {
      EXPECT_EQ(p.status, c.status) << c.body.dump() << " " << p.body;
      EXPECT_EQ(error_of(p).value("path", ""), c.path) << c.body.dump() << " " << p.body;
    } else {
      EXPECT_EQ(p.status, 400) << c.body.dump() << " " << p.body;
      EXPECT_EQ(error_of(p).value("path", ""), c.body.contains("state") ? "state" : "cycles") << p.body;
    }
  }
  // GET there reads a network of that name, which only a database from before these routes
  // can hold.
  EXPECT_EQ(d.get("/v1/networks/spread").status, 404);
  EXPECT_EQ(d.request("PUT", "/v1/networks/policy", "{}", {{"Content-Type", "application/json"}}).status, 405);
  // A document that is only spread may have any name; one that is stored may not.
  auto named = read_json(k_examples + "navigation.json");
  named["name"] = "spread";
  EXPECT_EQ(d.post("/v1/networks/spread", {{"network", named}}).status, 200);
  EXPECT_EQ(d.post("/v1/networks/policy", {{"network", named}}).status, 200);
}

TEST(Designer, ThePolicyAtRestIsTheChoiceInEveryStateAndSaysWhereNoneIsChosen) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  // The paper's network: GoToTarget whenever it can run; in {Enemy} reach_target 1.1 makes it
  // win the tie, stay_safe 1.1 makes Hide win it; {AtTarget} has nothing executable.
  for (const auto& [goal, winner] : {std::pair{"reach_target", "GoToTarget"}, std::pair{"stay_safe", "Hide"}}) {
    const auto r = d.post("/v1/networks/policy", {{"network", "navigation"}, {"priorities", {{goal, 1.1}}}});
    ASSERT_EQ(r.status, 200) << r.body;
    const auto p = r.json();
    EXPECT_EQ(p["conditions"], (json{"AtTarget", "Enemy"}));
    EXPECT_EQ(p["complete"], true);
    ASSERT_EQ(p["policy"].size(), 4U);
    EXPECT_EQ(p["policy"][0]["state"], json::array());
    EXPECT_EQ(p["policy"][0]["selected"], "GoToTarget");
    EXPECT_EQ(p["policy"][1]["state"], (json{"AtTarget"}));
    EXPECT_EQ(p["policy"][1]["selected"], nullptr);
    EXPECT_EQ(p["policy"][1]["executable"], json::array());
    EXPECT_EQ(p["policy"][2]["state"], (json{"Enemy"}));
    EXPECT_EQ(p["policy"][2]["selected"], winner) << goal;
    EXPECT_EQ(p["policy"][2]["executable"], (json{"GoToTarget", "Hide"}));
    EXPECT_EQ(p["policy"][3]["selected"], "Hide");
    EXPECT_GE(p["policy"][2]["cycles"].get<int>(), 1);
  }
  // A module that can run but that nothing activates (no precondition gives it the state's
  // activation, no goal or successor wants what it adds): θ decays towards 0 and never meets
  // α = 0, so the states where it alone can run are listed with no choice after the bound.
  const json idle = {{"name", "idle"},
                     {"conditions", {"Ready", "Other", "Done"}},
                     {"modules", {{{"name", "Wait"}, {"pre", json::array()}, {"add", {"Other"}}},
                                  {{"name", "Finish"}, {"pre", {"Ready"}}, {"add", {"Done"}}}}},
                     {"goals", {{{"name", "finish"}, {"literal", "Done"}}}}};
  const auto stalled = d.post("/v1/networks/policy", {{"network", idle}});
  ASSERT_EQ(stalled.status, 200) << stalled.body;
  const auto rows = stalled.json()["policy"];
  ASSERT_EQ(rows.size(), 8U);
  EXPECT_EQ(stalled.json()["cycle_bound"], 1000);
  for (const auto& row : rows) {
    const bool ready = std::find(row["state"].begin(), row["state"].end(), "Ready") != row["state"].end();
    if (ready) {
      EXPECT_EQ(row["selected"], "Finish") << row;
    } else {
      EXPECT_EQ(row["selected"], nullptr) << row;
      EXPECT_EQ(row["executable"], (json{"Wait"})) << row;
      EXPECT_EQ(row["cycles"], 1000) << row;
    }
  }
  // The office network has 10 conditions: all 1,024 states are listed, each with a choice or
  // with nothing executable.
  const auto office = d.post("/v1/networks/policy", {{"network", "office"}});
  ASSERT_EQ(office.status, 200) << office.body;
  EXPECT_EQ(office.json()["policy"].size(), 1024U);
  EXPECT_EQ(office.json()["complete"], true) << "ten conditions: all 1,024 states";
}

TEST(Designer, PutReplacesANetworkThatNoAgentUses) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  auto doc = read_json(k_examples + "navigation.json");
  doc["name"] = "mine";
  auto changed = doc;
  changed["goals"][0]["priority"] = 1.5;
  {
    Daemon d(db);
    ASSERT_EQ(d.post("/v1/networks", doc).status, 201);
    auto nobody = doc;
    nobody["name"] = "nobody";
    EXPECT_EQ(d.put("/v1/networks/nobody", nobody).status, 404);
    EXPECT_EQ(d.put("/v1/networks/nobody", doc).status, 404) << "the path's network is answered for first";
    EXPECT_EQ(d.put("/v1/networks/navigation", doc).status, 409) << "built in, whatever the body's name";
    auto other = changed;
    other["name"] = "theirs";
    const auto mismatch = d.put("/v1/networks/mine", other);
    EXPECT_EQ(mismatch.status, 422) << mismatch.body;
    EXPECT_EQ(error_of(mismatch)["path"], "name");
    auto broken = changed;
    broken["modules"][0]["add"][0] = "Nowhere";
    const auto invalid = d.put("/v1/networks/mine", broken);
    EXPECT_EQ(invalid.status, 422);
    EXPECT_EQ(error_of(invalid)["path"], "modules[0].add[0]");
    auto builtin = read_json(k_examples + "navigation.json");
    const auto refused = d.put("/v1/networks/navigation", builtin);
    EXPECT_EQ(refused.status, 409) << refused.body;
    EXPECT_EQ(d.get("/v1/networks/mine").json()["network"]["goals"][0]["priority"], 1.0) << "nothing changed";

    // An agent holds its network's document: while one uses it, it stays.
    const json agent = {{"network", "mine"}, {"learner", "san-rl"}, {"seed", 1}, {"world", {{"kind", "sim"}, {"map", "paper"}}}};
    const auto created = d.post("/v1/agents", agent);
    ASSERT_EQ(created.status, 201) << created.body;
    const auto id = created.json()["id"].get<std::int64_t>();
    const auto in_use = d.put("/v1/networks/mine", changed);
    EXPECT_EQ(in_use.status, 409) << in_use.body;
    EXPECT_NE(error_of(in_use)["message"].get<std::string>().find("agent " + std::to_string(id)), std::string::npos);
    ASSERT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id)).status, 204);
    const auto replaced = d.put("/v1/networks/mine", changed);
    ASSERT_EQ(replaced.status, 200) << replaced.body;
    EXPECT_EQ(replaced.json()["network"]["goals"][0]["priority"], 1.5);
    // A new agent has the new document (its default priority), read again after the replace.
    const auto fresh = d.post("/v1/agents", agent);
    ASSERT_EQ(fresh.status, 201) << fresh.body;
    EXPECT_EQ(fresh.json()["priorities"]["reach_target"], 1.5) << fresh.body;
  }
  Daemon again(db);  // committed: kept across a restart
  EXPECT_EQ(again.get("/v1/networks/mine").json()["network"]["goals"][0]["priority"], 1.5);
}

// A network of many modules, each of which can run in some state and none of which is ever
// chosen (θ far above what normalisation lets an activation reach).
json heavy_network(int modules) {
  json conditions = json::array(), list = json::array();
  for (int c = 0; c < 11; ++c) conditions.push_back("c" + std::to_string(c));
  conditions.push_back("z");
  for (int x = 0; x < modules; ++x)
    list.push_back({{"name", "m" + std::to_string(x)}, {"pre", {"c" + std::to_string(x % 11)}}, {"add", {"z"}}});
  return {{"name", "heavy"}, {"conditions", conditions}, {"modules", list},
          {"goals", {{{"name", "g"}, {"literal", "z"}}}}, {"params", {{"theta", 1e6}}}};
}

// The designer's heavy requests are worked out off the network threads (whatever the path's
// spelling), bounded in size, and ended by a shutdown.
TEST(Designer, HeavyRequestsHoldUpNoOtherRequestAndEndAtShutdown) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--threads", "2", "--max-policies", "4"});
  const auto heavy = heavy_network(3000);
  const auto too_big = d.post("/v1/networks/spread", {{"network", heavy}, {"cycles", 1000}});
  EXPECT_EQ(too_big.status, 400) << too_big.body.substr(0, 300);
  EXPECT_EQ(error_of(too_big)["path"], "cycles");
  EXPECT_NE(error_of(too_big)["message"].get<std::string>().find("at most 333 cycles"), std::string::npos) << too_big.body;
  // Policies at rest of 12 conditions and 3,000 modules: 1,000 cycles in every state.
  std::vector<std::future<sanrl::test::HttpResult>> asked;
  for (const char* target : {"/v1/networks/policy", "/v1/networks/policy/", "/v1/networks/%70olicy"})
    asked.push_back(std::async(std::launch::async, [&, target] {
      return d.request("POST", target, json{{"network", heavy}}.dump(), {{"Content-Type", "application/json"}});
    }));
  std::this_thread::sleep_for(300ms);
  for (const auto* target : {"/v1/health/live", "/v1/health", "/v1/networks"}) EXPECT_EQ(d.get(target).status, 200) << target;
  int running = 0;
  for (auto& f : asked) running += f.wait_for(0s) == std::future_status::timeout;
  EXPECT_EQ(running, 3) << "a policy of 3,000 stalled modules was done before the other requests";
  d.signal(SIGTERM);
  for (auto& f : asked) {
    const auto r = f.get();
    EXPECT_EQ(r.status, 503) << r.body.substr(0, 200);
    EXPECT_NE(r.body.find("shutting down"), std::string::npos) << r.body.substr(0, 200);
  }
  EXPECT_EQ(d.wait(30s), 0) << d.log();
}

}  // namespace
