// The REST contract in one process: api::handle_request over an AgentHost on a temporary
// SQLite file, runs executed when the test drains them, stream frames recorded. No socket,
// no sanrld, no sleeps: what the daemon tests show over HTTP, here with nothing between the
// request and the router.
#include "api/router.hpp"
#include "robot_bridge/robot_kind.hpp"

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/episode.hpp"
#include "api/agent_host.hpp"
#include "api/metrics.hpp"
#include "api/stream.hpp"
#include "api/values.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "storage/store.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using namespace sanrl;

// Keeps posted jobs until the test drains them, then runs them on the test's thread: a run
// is queued after its POST, finished after drain(), and nothing runs in between.
class QueuedExecutor final : public api::Executor {
 public:
  void post(std::function<void()> job) override { jobs_.push_back(std::move(job)); }
  [[nodiscard]] std::size_t pending() const { return jobs_.size(); }
  // Runs every job, those posted by jobs too; returns how many ran.
  int drain() {
    int ran = 0;
    for (; !jobs_.empty() && ran < 1000; ++ran) {
      auto job = std::move(jobs_.front());
      jobs_.pop_front();
      job();
    }
    return ran;
  }

 private:
  std::deque<std::function<void()>> jobs_;
};

// A client of every frame of every agent: each frame as the stream would send it (an
// episode rendered from its numbers), in the order the host published them.
class RecordingSink final : public api::FrameSink {
 public:
  struct Recorded {
    std::int64_t agent = 0;
    api::FrameKind kind = api::FrameKind::tick;
    json frame;
    bool barrier = false;
  };

  [[nodiscard]] bool has_subscribers(std::int64_t /*agent*/) const override { return true; }
  [[nodiscard]] double wanted_rate(std::int64_t /*agent*/, api::FrameKind /*kind*/) const override {
    return std::numeric_limits<double>::infinity();  // every tick and decision
  }
  void publish(std::int64_t agent, api::Frame frame) override {
    const auto text = frame.episode ? api::episode_frame(*frame.episode) : *frame.text;
    std::lock_guard lock(mutex_);  // requests on several threads publish at once
    frames_.push_back({agent, frame.kind, json::parse(text), frame.barrier});
  }
  void end(std::int64_t agent, const std::string& reason) override { ended_.emplace_back(agent, reason); }

  [[nodiscard]] std::vector<Recorded> of(std::int64_t agent, api::FrameKind kind) const {
    std::lock_guard lock(mutex_);
    std::vector<Recorded> out;
    for (const auto& r : frames_)
      if (r.agent == agent && r.kind == kind) out.push_back(r);
    return out;
  }
  [[nodiscard]] const std::vector<Recorded>& all() const { return frames_; }
  [[nodiscard]] const std::vector<std::pair<std::int64_t, std::string>>& ended() const { return ended_; }
  void clear() { frames_.clear(); }

 private:
  mutable std::mutex mutex_;
  std::vector<Recorded> frames_;
  std::vector<std::pair<std::int64_t, std::string>> ended_;
};

const json k_agent = {{"name", "scout"},
                      {"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 2002}};

// A host over a fresh database, started as sanrld starts it, and requests to its router
// written as a user sends them: method, target, body and headers.
class Router : public ::testing::Test {
 protected:
  Router()
      : store_(storage::open_store(dir_.path() + "/sanrl.db")),
        worlds_(with_robots()),
        host_(*store_, executor_, sink_, metrics_, worlds_) {
    options_.version = "0.0.0-test";
    host_.start();
  }
  // A run still queued is run out, so that the host's shutdown has nothing to wait for.
  ~Router() override { executor_.drain(); }

  api::Response request(const std::string& method, const std::string& target, const std::string& body = "",
                        const std::map<std::string, std::string>& headers = {}) {
    api::Request r;
    r.method = method;
    r.target = target;
    r.body = body;
    // The fields the server copies from the HTTP request.
    if (auto it = headers.find("Content-Type"); it != headers.end()) r.content_type = it->second;
    if (auto it = headers.find("Authorization"); it != headers.end()) r.authorization = it->second;
    if (auto it = headers.find("If-None-Match"); it != headers.end()) r.if_none_match = it->second;
    return api::handle_request(r, host_, metrics_, options_);
  }
  api::Response get(const std::string& target) { return request("GET", target); }
  api::Response post(const std::string& target, const json& body) {
    return request("POST", target, body.dump(), {{"Content-Type", "application/json"}});
  }
  api::Response put(const std::string& target, const json& body) {
    return request("PUT", target, body.dump(), {{"Content-Type", "application/json"}});
  }

  std::int64_t create_agent(const json& body = k_agent) {
    const auto r = post("/v1/agents", body);
    EXPECT_EQ(r.status, 201) << r.body;
    return json::parse(r.body)["id"].get<std::int64_t>();
  }

  // The kinds of world sanrld registers: the built-in ones and the robot's.
  static api::WorldKinds with_robots() {
    api::WorldKinds kinds;
    kinds.add(robot_bridge::robot_world_kind());
    return kinds;
  }

  sanrl::test::TempDir dir_;
  std::unique_ptr<storage::Store> store_;
  api::WorldKinds worlds_;
  QueuedExecutor executor_;
  RecordingSink sink_;
  api::Metrics metrics_;
  api::RouterOptions options_;
  api::AgentHost host_;  // last: it goes before what it uses
};

json body(const api::Response& r) { return json::parse(r.body); }

std::string agent_path(std::int64_t id) { return "/v1/agents/" + std::to_string(id); }

// The requests the server works out off its network threads: an agent's policy and the
// designer's spreading, and nothing else.
TEST(RouterComputed, OnlyPoliciesAndSpreadingAreComputed) {
  const auto computed = [](const char* method, const char* target) {
    sanrl::api::Request r;
    r.method = method;
    r.target = target;
    return sanrl::api::is_computed(r);
  };
  EXPECT_TRUE(computed("GET", "/v1/agents/3/policy"));
  EXPECT_TRUE(computed("GET", "/v1/agents/x/policy?a=1"));  // the router answers it (404, 400) there
  EXPECT_FALSE(computed("PUT", "/v1/agents/3/policy"));
  EXPECT_FALSE(computed("GET", "/v1/agents//policy"));
  EXPECT_FALSE(computed("GET", "/v1/agents/3/policyx"));
  EXPECT_FALSE(computed("GET", "/v1/agents/3/x/policy"));
  EXPECT_FALSE(computed("GET", "/v1/agents/3/qtable"));
  EXPECT_FALSE(computed("GET", "/v1/health"));
  EXPECT_TRUE(computed("POST", "/v1/networks/spread"));
  EXPECT_TRUE(computed("POST", "/v1/networks/policy?x=1"));
  EXPECT_TRUE(computed("POST", "/v1/networks/validate"));
  EXPECT_TRUE(computed("POST", "/v1/networks/spread/")) << "as the router reads it";
  EXPECT_TRUE(computed("POST", "/v1/networks/%73pread"));
  EXPECT_TRUE(computed("GET", "/v1/agents/3/policy/"));
  EXPECT_FALSE(computed("GET", "/v1/networks/spread"));
  EXPECT_FALSE(computed("POST", "/v1/networks"));
}

TEST_F(Router, HealthSaysOkWithTheVersionAndOnlyAnswersGet) {
  const auto r = get("/v1/health");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  const auto h = body(r);
  EXPECT_EQ(h["status"], "ok");
  EXPECT_EQ(h["version"], "0.0.0-test");
  EXPECT_EQ(h["agents"], 0);
  EXPECT_EQ(h["active_runs"], 0);
  const auto posted = request("POST", "/v1/health", "{}", {{"Content-Type", "application/json"}});
  EXPECT_EQ(posted.status, 405);
  EXPECT_EQ(body(posted)["error"]["code"], "method_not_allowed");
  EXPECT_EQ(posted.headers.at("Allow"), "GET");
}

TEST_F(Router, ATokenGuardsEveryChangeAndNoRead) {
  options_.token = "s3cret-token";
  const std::string agent = k_agent.dump();
  auto with = [](std::string auth) {
    return std::map<std::string, std::string>{{"Content-Type", "application/json"}, {"Authorization", std::move(auth)}};
  };
  for (const char* wrong : {"", "Bearer wrong-token!", "Bearer s3cret-token-and-more", "s3cret-token", "Basic s3cret-token"}) {
    const auto r = request("POST", "/v1/agents", agent, with(wrong));
    EXPECT_EQ(r.status, 401) << wrong;
    EXPECT_EQ(body(r)["error"]["code"], "unauthorized") << wrong;
    EXPECT_EQ(r.headers.at("WWW-Authenticate"), "Bearer");
  }
  EXPECT_EQ(get("/v1/agents").status, 200) << "reading needs no token";
  EXPECT_TRUE(body(get("/v1/agents"))["items"].empty()) << "nothing was created";
  const auto ok = request("POST", "/v1/agents", agent, with("Bearer s3cret-token"));
  ASSERT_EQ(ok.status, 201) << ok.body;
  const auto base = agent_path(body(ok)["id"].get<std::int64_t>());
  EXPECT_EQ(request("PUT", base + "/priorities", R"({"stay_safe":1.5})", with("bearer s3cret-token")).status, 200)
      << "the scheme is case-insensitive";
  EXPECT_EQ(request("PUT", base + "/priorities", R"({"stay_safe":2})", with("")).status, 401);
  EXPECT_EQ(request("POST", base + "/runs", R"({"mode":"train","episodes":1})", with("")).status, 401);
  EXPECT_EQ(executor_.pending(), 0U) << "no run was started";
  EXPECT_EQ(request("DELETE", base).status, 401);
  EXPECT_EQ(body(get(base + "/priorities"))["stay_safe"], 1.5);
  EXPECT_EQ(request("DELETE", base, "", {{"Authorization", "Bearer s3cret-token"}}).status, 204);
  EXPECT_EQ(get(base).status, 404);
}

TEST_F(Router, AgentsAreCreatedListedReadAndDeleted) {
  const auto created = post("/v1/agents", k_agent);
  ASSERT_EQ(created.status, 201) << created.body;
  const auto agent = body(created);
  const auto id = agent["id"].get<std::int64_t>();
  EXPECT_GE(id, 1);
  EXPECT_EQ(agent["name"], "scout");
  EXPECT_EQ(agent["network"], "navigation");
  EXPECT_EQ(agent["learner"], "san-rl");
  EXPECT_EQ(agent["world"], k_agent["world"]);
  EXPECT_EQ(agent["seed"], 2002);
  EXPECT_EQ(agent["priorities"], json({{"reach_target", 1.0}, {"stay_safe", 1.0}}));
  EXPECT_EQ(agent["episodes"], 0);
  EXPECT_TRUE(agent["run"].is_null());
  EXPECT_EQ(agent["params"]["theta"], 45) << "shown with the network's parameters";

  const auto base = agent_path(id);
  EXPECT_EQ(body(get(base)), agent) << "read back as created";
  const auto list = body(get("/v1/agents"));
  ASSERT_EQ(list["items"].size(), 1U);
  EXPECT_EQ(list["items"][0], agent);
  EXPECT_EQ(body(get("/v1/health"))["agents"], 1);
  EXPECT_EQ(get(base + "/").status, 200) << "a trailing slash is the same resource";

  const auto deleted = request("DELETE", base);
  EXPECT_EQ(deleted.status, 204);
  EXPECT_TRUE(deleted.body.empty());
  ASSERT_EQ(sink_.ended().size(), 1U) << "its streams are ended";
  EXPECT_EQ(sink_.ended()[0].first, id);
  EXPECT_NE(sink_.ended()[0].second.find("deleted"), std::string::npos);
  EXPECT_EQ(get(base).status, 404);
  EXPECT_EQ(request("DELETE", base).status, 404);
  EXPECT_TRUE(body(get("/v1/agents"))["items"].empty());
  EXPECT_GT(create_agent(), id) << "a deleted agent's id is not handed out again";
}

// A network with continuous conditions (docs/algorithm.md §6) is stored and read back as
// written; an agent on it needs a world with its sensors: the simulator has them, a symbolic
// world does not, and the refusal names the condition. Agents show and take the new
// parameters with the others.
TEST_F(Router, ContinuousConditionsAreStoredAndNeedAWorldWithTheSensor) {
  json doc = body(get("/v1/networks/navigation"))["network"];
  doc["name"] = "sensed";
  doc["conditions"].push_back({{"name", "EnemyNear"},
                               {"sensor", "enemy_distance"},
                               {"activator", {{"kind", "ramp"}, {"from", 3.0}, {"to", 8.0}, {"inverse", true}}}});
  doc["params"]["executability"] = 0.25;
  const auto stored = post("/v1/networks", doc);
  ASSERT_EQ(stored.status, 201) << stored.body;
  EXPECT_EQ(body(get("/v1/networks/sensed"))["network"], doc) << "read back as written";

  doc["name"] = "battery";
  doc["conditions"][2] = {{"name", "Low"}, {"sensor", "battery"}};
  ASSERT_EQ(post("/v1/networks", doc).status, 201);
  const auto refused = post("/v1/agents", {{"network", "battery"}, {"learner", "san-rl"},
                                           {"world", {{"kind", "sim"}, {"map", "paper"}}}});
  EXPECT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(body(refused)["error"]["path"], "world");
  EXPECT_NE(body(refused)["error"]["message"].get<std::string>().find(
                R"(conditions[2].sensor: the world provides no sensor "battery" (it provides enemy_distance, )"
                R"(in_fire_range, health, target_distance, time_left))"),
            std::string::npos)
      << refused.body;
  EXPECT_TRUE(body(get("/v1/agents"))["items"].empty());
  // A robot's navigation task has the simulator's sensors; another is refused when the agent is
  // made, not when its run starts.
  const json robot_world = {{"kind", "robot"}, {"url", "ws://127.0.0.1:9"}, {"map", "paper"}};
  const auto robot = post("/v1/agents", {{"network", "battery"}, {"learner", "san-rl"}, {"world", robot_world}});
  EXPECT_EQ(robot.status, 422) << robot.body;
  EXPECT_NE(body(robot)["error"]["message"].get<std::string>().find(
                R"(conditions[2].sensor: the world provides no sensor "battery" (it provides enemy_distance, )"),
            std::string::npos)
      << robot.body;
  EXPECT_TRUE(body(get("/v1/agents"))["items"].empty());
  const auto on_robot = post("/v1/agents", {{"network", "sensed"}, {"learner", "san-rl"}, {"world", robot_world}});
  ASSERT_EQ(on_robot.status, 201) << on_robot.body;
  ASSERT_EQ(request("DELETE", "/v1/agents/" + std::to_string(body(on_robot)["id"].get<std::int64_t>())).status, 204);

  const auto created = post("/v1/agents", {{"network", "sensed"}, {"learner", "san-rl"},
                                           {"world", {{"kind", "sim"}, {"map", "paper"}}}, {"seed", 3}});
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(body(created)["params"]["executability"], 0.25);
  EXPECT_EQ(body(created)["params"]["truth_step"], 0.25);
  EXPECT_EQ(body(created)["params"]["decision_period"], 2.0);

  auto with_threshold = k_agent;
  with_threshold["params"] = {{"executability", 0.75}, {"decision_period", 0.5}};
  const auto overridden = post("/v1/agents", with_threshold);
  ASSERT_EQ(overridden.status, 201) << overridden.body;
  EXPECT_EQ(body(overridden)["params"]["executability"], 0.75);
  EXPECT_EQ(body(overridden)["params"]["decision_period"], 0.5);
  for (const auto& [key, value] : {std::pair{"executability", 0.0}, std::pair{"truth_step", 1.5},
                                   std::pair{"decision_period", -1.0}}) {
    with_threshold["params"] = {{key, value}};
    const auto bad = post("/v1/agents", with_threshold);
    EXPECT_EQ(bad.status, 400) << bad.body;
    EXPECT_EQ(body(bad)["error"]["path"], std::string("params.") + key);
  }
}

// A symbolic world's quantities are its sensors (issue 18): a continuous condition reads one,
// the run's ticks carry it, and the inline world is stored with them; a change of a quantity the
// world lacks is a 422 naming the field, and nothing is stored.
TEST_F(Router, ASymbolicWorldsQuantitiesAreSensors) {
  const json rover = json::parse(R"({
    "name": "rover",
    "conditions": ["Done", {"name": "BatteryLow", "sensor": "battery",
                            "activator": {"kind": "ramp", "from": 0.2, "to": 0.4, "inverse": true}}],
    "modules": [{"name": "Work", "pre": ["!BatteryLow", "!Done"], "add": ["Done"]},
                {"name": "Recharge", "pre": ["BatteryLow"], "add": ["!BatteryLow"]}],
    "goals": [{"name": "done", "literal": "Done"}]})");
  ASSERT_EQ(post("/v1/networks", rover).status, 201);
  json world = json::parse(R"({"kind": "symbolic", "name": "rover", "tick": 0.5, "horizon": 30,
    "quantities": [{"name": "battery", "initial": 0.25, "min": 0, "max": 1, "rate": -0.01}],
    "modules": [{"name": "Work", "duration": 2, "changes": {"battery": -0.2}},
                {"name": "Recharge", "duration": 1, "changes": {"battery": 0.6}}]})");
  auto bad = world;
  bad["modules"][1]["changes"] = {{"fuel", 1}};
  const auto refused = post("/v1/agents", {{"network", "rover"}, {"learner", "san-rl"}, {"world", bad}});
  EXPECT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(body(refused)["error"]["path"], "world.modules[1].changes.fuel");
  EXPECT_TRUE(body(get("/v1/agents"))["items"].empty());

  const auto created = post("/v1/agents", {{"network", "rover"}, {"learner", "san-rl"}, {"world", world}, {"seed", 5}});
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(body(created)["world"]["quantities"][0]["rate"], -0.01) << "stored whole";
  const auto id = body(created)["id"].get<std::int64_t>();
  ASSERT_EQ(post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 3}}).status, 202);
  EXPECT_EQ(executor_.drain(), 1);
  const auto episodes = body(get(agent_path(id) + "/episodes"));
  ASSERT_EQ(episodes["total"], 3);
  for (const auto& e : episodes["items"]) EXPECT_EQ(e["outcome"], "achieved") << e;
  const auto ticks = sink_.of(id, api::FrameKind::tick);
  ASSERT_FALSE(ticks.empty());
  double low = 1, high = 0;
  for (const auto& t : ticks) {
    const double b = t.frame["readings"]["battery"].get<double>();
    low = std::min(low, b), high = std::max(high, b);
    EXPECT_EQ(t.frame["conditions"]["BatteryLow"].get<bool>(), b <= 0.3) << t.frame;
  }
  EXPECT_LT(low, 0.3) << "it starts low";
  EXPECT_GT(high, 0.8) << "and recharges";
}

// The built-in navigation-continuous in the simulator: a run trains, its ticks carry every
// sensor's reading, and it decides more often than the boolean network, on the truths' moves
// and every decision_period, but a bounded number of times an episode.
TEST_F(Router, AContinuousAgentTrainsAndItsTicksCarryTheReadings) {
  auto agent = k_agent;
  agent["network"] = "navigation-continuous";
  const auto created = post("/v1/agents", agent);
  ASSERT_EQ(created.status, 201) << created.body;
  const auto id = body(created)["id"].get<std::int64_t>();
  const auto base = agent_path(id);
  ASSERT_EQ(post(base + "/runs", {{"mode", "train"}, {"episodes", 6}}).status, 202);
  EXPECT_EQ(executor_.drain(), 1);
  const auto episodes = body(get(base + "/episodes"));
  ASSERT_EQ(episodes["total"], 6);
  const auto ticks = sink_.of(id, api::FrameKind::tick);
  ASSERT_FALSE(ticks.empty());
  const auto& first = ticks.front().frame;
  for (const char* sensor : {"enemy_distance", "in_fire_range", "health", "target_distance", "time_left"})
    EXPECT_TRUE(first["readings"][sensor].is_number()) << sensor << ": " << first;
  EXPECT_NEAR(first["readings"]["enemy_distance"].get<double>(), 10, 0.2) << "the paper's enemy, 10 m ahead";
  EXPECT_NEAR(first["readings"]["time_left"].get<double>(), 60 - first["time"].get<double>(), 1e-9);

  const auto boolean = create_agent();
  ASSERT_EQ(post(agent_path(boolean) + "/runs", {{"mode", "train"}, {"episodes", 6}}).status, 202);
  EXPECT_EQ(executor_.drain(), 1);
  std::int64_t continuous_decisions = 0, boolean_decisions = 0;
  double continuous_time = 0;
  for (const auto& e : episodes["items"]) {
    continuous_decisions += e["decisions"].get<std::int64_t>();
    continuous_time += e["duration"].get<double>();
  }
  const auto boolean_episodes = body(get(agent_path(boolean) + "/episodes"));
  for (const auto& e : boolean_episodes["items"]) boolean_decisions += e["decisions"].get<std::int64_t>();
  EXPECT_GT(continuous_decisions, boolean_decisions);
  // At most one a tick, and with decision_period 2 s at least one per 2 s of episode.
  EXPECT_GE(static_cast<double>(continuous_decisions), continuous_time / 2.0);
  EXPECT_LT(static_cast<double>(continuous_decisions), continuous_time / 0.05);
}

// values: linear (docs/algorithm.md §6.6) on the continuous network: the agent shows it, a run
// learns weights over the truths' features, /qtable shows them beside the visited pairs'
// values, and /policy samples the values over a grid of readings.
TEST_F(Router, ALinearAgentLearnsWeightsThatAreStoredAndSampled) {
  auto agent = k_agent;
  agent["network"] = "navigation-continuous";
  agent["learner"] = "san-rl-vector";
  agent["params"] = {{"values", "linear"}};
  const auto created = post("/v1/agents", agent);
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(body(created)["params"]["values"], "linear");
  EXPECT_EQ(body(get(agent_path(create_agent())))["params"]["values"], "table") << "the default";
  const auto id = body(created)["id"].get<std::int64_t>();
  const auto base = agent_path(id);
  ASSERT_EQ(post(base + "/runs", {{"mode", "train"}, {"episodes", 20}}).status, 202);
  EXPECT_EQ(executor_.drain(), 1);

  const auto q = body(get(base + "/qtable"));
  EXPECT_EQ(q["values"], "linear");
  const auto& features = q["weights"]["features"];
  ASSERT_TRUE(features.is_array()) << q;
  const auto conditions = body(get("/v1/networks/navigation-continuous"))["network"]["conditions"].size();
  EXPECT_EQ(features.size(), 1 + conditions + conditions * (conditions - 1) / 2) << features;
  EXPECT_EQ(features[0], "@bias");
  double moved = 0;
  for (const auto& [module, by_goal] : q["weights"]["modules"].items()) {
    ASSERT_EQ(by_goal.size(), 2U) << module << ": a vector per goal";
    for (const auto& [goal, w] : by_goal.items()) {
      ASSERT_EQ(w.size(), features.size()) << module << " " << goal;
      for (const auto& v : w) moved += std::abs(v.get<double>());
    }
  }
  EXPECT_GT(moved, 0) << "the run moved the weights";
  ASSERT_FALSE(q["entries"].empty()) << "the pairs the agent tried, valued by the weights";
  for (const auto& e : q["entries"]) EXPECT_GT(e["visits"].get<double>(), 0) << e;

  const auto policy = body(get(base + "/policy"));
  const auto& samples = policy["samples"];
  ASSERT_TRUE(samples.is_array()) << policy.dump().substr(0, 400);
  ASSERT_FALSE(samples.empty());
  EXPECT_LE(samples.size(), 1024U);
  // A ramp is sampled at readings from its from to its to: distinct readings of enemy_distance.
  std::set<double> distances;
  for (const auto& sample : samples) {
    ASSERT_EQ(sample["truths"].size(), conditions) << sample;
    ASSERT_EQ(sample["values"].size(), q["modules"].size()) << sample;
    if (sample["readings"].contains("enemy_distance")) distances.insert(sample["readings"]["enemy_distance"].get<double>());
  }
  EXPECT_GE(distances.size(), 3U);
  // Values that vary with the readings: not one value per module everywhere.
  std::set<double> hide_values;
  for (const auto& sample : samples) hide_values.insert(sample["values"]["Hide"].get<double>());
  EXPECT_GT(hide_values.size(), 2U);
}

// Two ramps on one sensor: the grid varies their truths apart, so a sample gives no one reading
// of that sensor, and the other ramp's sensor keeps its readings.
TEST_F(Router, PolicySamplesLeaveOutASensorTwoRampsRead) {
  auto net = body(get("/v1/networks/navigation-continuous"))["network"];
  net["name"] = "two-ramps";
  net["conditions"].push_back(
      {{"name", "EnemyFar"}, {"sensor", "enemy_distance"}, {"activator", {{"kind", "ramp"}, {"from", 8}, {"to", 12}}}});
  ASSERT_EQ(post("/v1/networks", net).status, 201);
  auto agent = k_agent;
  agent["network"] = "two-ramps";
  agent["params"] = {{"values", "linear"}};
  const auto id = create_agent(agent);
  const auto samples = body(get(agent_path(id) + "/policy"))["samples"];
  ASSERT_FALSE(samples.empty());
  std::set<double> far;
  for (const auto& sample : samples) {
    EXPECT_FALSE(sample["readings"].contains("enemy_distance")) << sample;
    EXPECT_TRUE(sample["readings"].contains("health")) << sample;
    far.insert(sample["truths"]["EnemyFar"].get<double>());
  }
  EXPECT_GE(far.size(), 3U) << "its truths are still sampled";
}

// Linear values on a network too large for them (the features grow with the square of the
// conditions) are refused naming params.values, and the same network with a table is fine.
TEST_F(Router, LinearValuesTooLargeForTheNetworkAreRefused) {
  json net = {{"name", "wide"}, {"conditions", json::array()}, {"modules", json::array()}, {"goals", json::array()}};
  for (int c = 0; c < 150; ++c) net["conditions"].push_back("C" + std::to_string(c));
  for (int m = 0; m < 100; ++m)
    net["modules"].push_back({{"name", "M" + std::to_string(m)}, {"pre", json::array()}, {"add", {"C" + std::to_string(m)}}});
  ASSERT_EQ(post("/v1/networks", net).status, 201);
  json agent = {{"network", "wide"}, {"learner", "san-rl"}, {"world", {{"kind", "symbolic"}, {"domain", "office"}}}};
  agent["params"] = {{"values", "linear"}};
  const auto before = body(get("/v1/agents"))["total"];
  const auto refused = post("/v1/agents", agent);
  ASSERT_EQ(refused.status, 400) << refused.body;
  EXPECT_EQ(body(refused)["error"]["path"], "params.values");
  EXPECT_NE(body(refused)["error"]["message"].get<std::string>().find("1132600 weights"), std::string::npos) << refused.body;
  EXPECT_EQ(body(get("/v1/agents"))["total"], before) << "nothing was created";
}

// What the daemon stores of a linear learner after each episode (touched_rows, upserted as the
// store does) gives back, loaded into a new learner, exactly its weights and visits: nothing
// a run learnt is only in memory.
TEST(LinearValuesStored, TheRowsOfEachEpisodeGiveBackTheWeights) {
  auto net = std::make_shared<const agent::SpreadingNetwork>(
      agent::parse_network(sim::builtin_network_json("navigation-continuous")).value());
  for (const auto kind : {agent::LearnerKind::san_rl, agent::LearnerKind::san_rl_vector}) {
    auto params = agent::default_params(kind);
    params.values = agent::ValueKind::linear;
    auto learner = agent::make_learner(kind, net, params, 5);
    sim::NavigationWorld world(*sim::builtin_map("paper"));
    const auto binding = agent::WorldBinding::bind(net->network(), world).value();
    std::map<std::tuple<std::string, std::string, std::string, std::string>, storage::QValueRecord> stored;
    for (std::uint64_t e = 0; e < 15; ++e) {
      (void)agent::run_episode(*learner, world, binding, 40 + e, agent::EpisodeMode::train);
      for (const auto& r : api::touched_rows(*learner)) stored[{r.state, r.module, r.goal, r.feature}] = r;
    }
    std::vector<storage::QValueRecord> rows;
    for (const auto& [key, r] : stored) rows.push_back(r);
    auto back = agent::make_learner(kind, net, params, 0);
    api::load_values(*back, rows);
    ASSERT_EQ(back->linear_values().size(), learner->linear_values().size());
    EXPECT_GT(learner->linear_values()[0].weights().norm(), 0);
    for (std::size_t t = 0; t < learner->linear_values().size(); ++t)
      EXPECT_TRUE(back->linear_values()[t] == learner->linear_values()[t]) << agent::to_string(kind) << " table " << t;
    EXPECT_TRUE(back->visits() == learner->visits()) << agent::to_string(kind);
  }
}

// The list is paged as runs and episodes are: offset, limit, total; ids in order, whatever
// was deleted between them; bad pages are 400 naming the parameter and change nothing.
TEST_F(Router, AgentsAreListedAPageAtATime) {
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 7; ++i) ids.push_back(create_agent());
  ASSERT_EQ(request("DELETE", agent_path(ids[2])).status, 204);
  ids.erase(ids.begin() + 2);

  const auto all = body(get("/v1/agents"));
  EXPECT_EQ(all["total"], 6);
  EXPECT_EQ(all["offset"], 0);
  EXPECT_EQ(all["limit"], 100) << "the default page";
  ASSERT_EQ(all["items"].size(), 6U);
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(all["items"][i]["id"], ids[i]);

  const auto page = body(get("/v1/agents?offset=2&limit=3"));
  EXPECT_EQ(page["total"], 6);
  EXPECT_EQ(page["offset"], 2);
  EXPECT_EQ(page["limit"], 3);
  ASSERT_EQ(page["items"].size(), 3U);
  EXPECT_EQ(page["items"][0], body(get(agent_path(ids[2])))) << "each item is the agent as GET shows it";
  EXPECT_EQ(page["items"][2]["id"], ids[4]);
  const auto tail = body(get("/v1/agents?offset=5&limit=3"));
  ASSERT_EQ(tail["items"].size(), 1U);
  EXPECT_EQ(tail["items"][0]["id"], ids[5]);
  const auto past = body(get("/v1/agents?offset=6"));
  EXPECT_EQ(past["total"], 6);
  EXPECT_TRUE(past["items"].empty()) << "past the end: an empty page";

  for (const char* target : {"/v1/agents?limit=0", "/v1/agents?limit=1001", "/v1/agents?limit=x", "/v1/agents?offset=-1",
                             "/v1/agents?offset=1.5", "/v1/agents?offset=", "/v1/agents?limit=2&limit=3",
                             "/v1/agents?page=2"}) {
    const auto r = get(target);
    EXPECT_EQ(r.status, 400) << target;
    const std::string name = std::string(target).find("page") != std::string::npos     ? "page"
                             : std::string(target).find("offset") != std::string::npos ? "offset"
                                                                                      : "limit";
    EXPECT_EQ(body(r)["error"]["path"], name) << target;
  }
  EXPECT_EQ(body(get("/v1/agents"))["total"], 6) << "nothing changed";
}

// GET serves the agent's serialised text until it changes: every change shows at once.
TEST_F(Router, AnAgentReadAfterAChangeShowsTheChange) {
  const auto id = create_agent();
  const auto base = agent_path(id);
  const auto before = body(get(base));
  EXPECT_EQ(body(get(base)), before) << "read twice, the same";

  ASSERT_EQ(put(base + "/priorities", {{"stay_safe", 2.5}}).status, 200);
  EXPECT_EQ(body(get(base))["priorities"]["stay_safe"], 2.5);
  EXPECT_EQ(body(get("/v1/agents"))["items"][0]["priorities"]["stay_safe"], 2.5);

  ASSERT_EQ(put(base + "/world", {{"kind", "sim"}, {"map", "fig6"}}).status, 200);
  EXPECT_EQ(body(get(base))["world"]["map"], "fig6");

  const auto run = post(base + "/runs", {{"mode", "train"}, {"episodes", 2}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto queued = body(get(base));
  EXPECT_EQ(queued["run"]["status"], "queued");
  EXPECT_EQ(queued["run"]["id"], body(run)["id"]);
  executor_.drain();
  const auto after = body(get(base));
  EXPECT_TRUE(after["run"].is_null()) << "the run has ended";
  EXPECT_EQ(after["episodes"], 2) << "the learning shows";
  EXPECT_EQ(body(get("/v1/agents"))["items"][0], after);

  const auto again = post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(again.status, 202);
  ASSERT_EQ(request("DELETE", base + "/runs/" + std::to_string(body(again)["id"].get<std::int64_t>())).status, 202);
  EXPECT_TRUE(body(get(base))["run"].is_null()) << "a queued run cancelled";
  ASSERT_EQ(request("DELETE", base).status, 204);
  EXPECT_EQ(get(base).status, 404);
  EXPECT_EQ(body(get("/v1/agents"))["total"], 0);
}

// What daemon_test.cpp sends over HTTP, here straight to the router: status, code and path
// as the contract (openapi.yaml) gives them, and nothing changes.
TEST_F(Router, BadRequestsGetTheirStatusCodeAndPathAndChangeNothing) {
  const auto id = create_agent();
  const auto base = agent_path(id);
  const auto before_agent = body(get(base));
  const auto before_agents = body(get("/v1/agents"));
  const json bad_network = {{"name", "broken"},
                            {"conditions", {"A"}},
                            {"modules", {{{"name", "M"}, {"pre", {"Enemi"}}, {"add", {"A"}}}}},
                            {"goals", json::array()}};
  const std::string nav = R"("network":"navigation","learner":"san-rl")";
  const std::string sim = R"("world":{"kind":"sim","map":"paper"})";
  struct Case {
    const char* what;
    std::string method, target, body;
    bool json_type;
    int status;
    const char* code;
    const char* path;  // nullptr: the error names none
  };
  const Case cases[] = {
      {"malformed JSON", "PUT", base + "/priorities", "{\"stay_safe\": ", true, 400, "invalid_json", "stay_safe"},
      {"a key twice", "PUT", base + "/priorities", R"({"stay_safe":1,"stay_safe":2})", true, 400, "invalid_json", "stay_safe"},
      {"a nested key twice", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"alpha":0.1,"alpha":0.2}})", true,
       400, "invalid_json", "params.alpha"},
      {"nested 300 deep", "PUT", base + "/priorities", std::string(300, '[') + std::string(300, ']'), true, 400,
       "invalid_json", nullptr},
      {"wrong type", "PUT", base + "/priorities", R"({"stay_safe":"high"})", true, 400, "bad_request", "stay_safe"},
      {"not an object", "PUT", base + "/priorities", "[1,2]", true, 400, "bad_request", nullptr},
      {"NaN", "PUT", base + "/priorities", R"({"stay_safe":NaN})", true, 400, "invalid_json", "stay_safe"},
      {"infinite", "PUT", base + "/priorities", R"({"stay_safe":1e999})", true, 400, "invalid_json", "stay_safe"},
      {"negative", "PUT", base + "/priorities", R"({"stay_safe":-1})", true, 400, "bad_request", "stay_safe"},
      {"invalid UTF-8 in a body", "PUT", base + "/priorities", "{\"stay_safe\xff\":1}", true, 400, "invalid_json", nullptr},
      {"unknown goal", "PUT", base + "/priorities", R"({"speed":2})", true, 400, "bad_request", "speed"},
      {"empty goal name", "PUT", base + "/priorities", R"({"":2})", true, 400, "bad_request", R"("")"},
      {"a NUL in a name", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"name":"a\u0000b"})", true, 400, "bad_request", "name"},
      {"name of 129 characters", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"name":")" + std::string(129, 'a') + "\"}",
       true, 400, "bad_request", "name"},
      {"invalid UTF-8 in a path", "GET", "/v1/networks/%ff", "", false, 404, "not_found", nullptr},
      {"invalid UTF-8 in an agent path", "GET", "/v1/agents/%ff", "", false, 404, "not_found", nullptr},
      {"unknown field", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"colour":"red"})", true, 400, "bad_request",
       "colour"},
      {"unknown learner", "POST", "/v1/agents", R"({"network":"navigation","learner":"sarsa",)" + sim + "}", true, 400,
       "bad_request", "learner"},
      {"bad learner param", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"alpha":3}})", true, 400,
       "bad_request", "params.alpha"},
      {"bad SAN param", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"theta_decay":1.5}})", true, 400,
       "bad_request", "params.theta_decay"},
      {"SAN param pi", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"pi":0}})", true, 400, "bad_request",
       "params.pi"},
      {"unknown values", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"values":"cubic"}})", true, 400,
       "bad_request", "params.values"},
      {"values not a name", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"params":{"values":1}})", true, 400,
       "bad_request", "params.values"},
      {"values of q-learning", "POST", "/v1/agents",
       R"({"network":"navigation","learner":"q-learning",)" + sim + R"(,"params":{"values":"linear"}})", true, 400,
       "bad_request", "params.values"},
      {"negative seed", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"seed":-1})", true, 400, "bad_request", "seed"},
      {"seed beyond 2^63", "POST", "/v1/agents", "{" + nav + "," + sim + R"(,"seed":18446744073709551615})", true, 400,
       "bad_request", "seed"},
      {"no world", "POST", "/v1/agents", "{" + nav + "}", true, 400, "bad_request", "world"},
      {"robot world without url", "POST", "/v1/agents", "{" + nav + R"(,"world":{"kind":"robot"}})", true, 400,
       "bad_request", "world.url"},
      {"robot world bad topic", "POST", "/v1/agents",
       "{" + nav + R"(,"world":{"kind":"robot","url":"ws://127.0.0.1:9090","topics":{"odom":{"topic":"odom topic"}}}})",
       true, 400, "bad_request", "world.topics.odom.topic"},
      {"unknown world kind", "POST", "/v1/agents", "{" + nav + R"(,"world":{"kind":"symbolc"}})", true, 400,
       "bad_request", "world.kind"},
      {"unknown network", "POST", "/v1/agents", R"({"network":"nope","learner":"san-rl",)" + sim + "}", true, 404,
       "not_found", "network"},
      {"unknown map", "POST", "/v1/agents", "{" + nav + R"(,"world":{"kind":"sim","map":"moon"}})", true, 404,
       "not_found", "world.map"},
      {"unknown domain", "POST", "/v1/agents",
       R"({"network":"office","learner":"san-rl","world":{"kind":"symbolic","domain":"kitchen"}})", true, 404,
       "not_found", "world.domain"},
      {"a world the network cannot run in", "POST", "/v1/agents",
       "{" + nav + R"(,"world":{"kind":"symbolic","domain":"office"}})", true, 422, "invalid_document",
       "world.initial[0]"},
      {"unknown agent", "GET", "/v1/agents/999", "", false, 404, "not_found", nullptr},
      {"unknown agent priorities", "PUT", "/v1/agents/999/priorities", R"({"stay_safe":1})", true, 404, "not_found",
       nullptr},
      {"unknown run", "GET", base + "/runs/999", "", false, 404, "not_found", nullptr},
      {"unknown network name", "GET", "/v1/networks/nope", "", false, 404, "not_found", nullptr},
      {"unknown path", "GET", "/v1/nothing", "", false, 404, "not_found", nullptr},
      {"wrong content type", "PUT", base + "/priorities", R"({"stay_safe":1.2})", false, 415, "unsupported_media_type",
       nullptr},
      {"invalid network", "POST", "/v1/networks", bad_network.dump(), true, 422, "invalid_document", "modules[0].pre[0]"},
      {"invalid map", "POST", "/v1/maps", R"({"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},"tick":-1})", true,
       422, "invalid_document", "tick"},
      {"a taken network name", "POST", "/v1/networks", body(get("/v1/networks/navigation"))["network"].dump(), true, 409,
       "conflict", "name"},
      {"bad run mode", "POST", base + "/runs", R"({"mode":"play","episodes":1})", true, 400, "bad_request", "mode"},
      {"too many episodes", "POST", base + "/runs", R"({"mode":"train","episodes":100000000})", true, 400,
       "bad_request", "episodes"},
      {"bad run pace", "POST", base + "/runs", R"({"mode":"train","episodes":1,"pace":"slow"})", true, 400,
       "bad_request", "pace"},
      {"unknown run field", "POST", base + "/runs", R"({"mode":"train","episodes":1,"speed":2})", true, 400,
       "bad_request", "speed"},
      {"bad episodes paging", "GET", base + "/episodes?limit=0", "", false, 400, "bad_request", "limit"},
      {"bad runs paging", "GET", base + "/runs?offset=-1", "", false, 400, "bad_request", "offset"},
      {"bad episodes mode", "GET", base + "/episodes?mode=play", "", false, 400, "bad_request", "mode"},
      {"unknown query parameter", "GET", base + "/episodes?zz=1", "", false, 400, "bad_request", "zz"},
      {"a query parameter given twice", "GET", base + "/episodes?limit=1&limit=2", "", false, 400, "bad_request",
       "limit"},
      {"a query where none is taken", "GET", base + "?verbose=1", "", false, 400, "bad_request", "verbose"},
      {"a query on a run start", "POST", base + "/runs?episodes=5", R"({"mode":"train","episodes":1})", true, 400,
       "bad_request", "episodes"},
      {"a world for an agent, bad url", "PUT", base + "/world", R"({"kind":"robot","url":"ws://"})", true, 400,
       "bad_request", "world.url"},
      {"a world for an agent, bad tick", "PUT", base + "/world", R"({"kind":"sim","map":"paper","tick":-1})", true, 400,
       "bad_request", "world.tick"},
  };
  for (const auto& c : cases) {
    std::map<std::string, std::string> headers;
    if (c.json_type) headers["Content-Type"] = "application/json";
    const auto r = request(c.method, c.target, c.body, headers);
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.body;
    json e;
    ASSERT_NO_THROW(e = body(r)) << c.what;
    EXPECT_EQ(e["error"]["code"], c.code) << c.what << ": " << r.body;
    EXPECT_FALSE(e["error"]["message"].get<std::string>().empty()) << c.what;
    if (c.path) {
      EXPECT_EQ(e["error"].value("path", "(none)"), c.path) << c.what << ": " << r.body;
    } else {
      EXPECT_FALSE(e["error"].contains("path")) << c.what << ": " << r.body;
    }
  }
  EXPECT_EQ(body(get(base)), before_agent) << "nothing changed";
  EXPECT_EQ(body(get("/v1/agents")), before_agents);
  EXPECT_EQ(executor_.pending(), 0U) << "no run was started";
  for (const auto& f : sink_.all()) EXPECT_NE(f.kind, api::FrameKind::priorities) << f.frame;
}

TEST_F(Router, UnknownResourcesAre404AndWrongMethods405) {
  const auto base = agent_path(create_agent());
  for (const char* target : {"/v1/agents/999", "/v1/agents/0", "/v1/agents/abc", "/v1/agents/999/qtable",
                             "/v1/agents/999/runs", "/v1/agents/999/episodes", "/v1/nothing", "/v2/agents", "/",
                             "/v1/maps/moon"}) {
    const auto r = get(target);
    EXPECT_EQ(r.status, 404) << target;
    EXPECT_EQ(body(r)["error"]["code"], "not_found") << target << ": " << r.body;
  }
  EXPECT_EQ(get(base + "/runs/abc").status, 404);
  const std::pair<std::string, std::string> wrong[] = {
      {"PATCH " + base, "GET, DELETE"},
      {"PUT " + base + "/runs", "GET, POST"},
      {"POST " + base + "/priorities", "GET, PUT"},
      {"GET " + base + "/world", "PUT"},
      {"DELETE " + base + "/qtable", "GET"},
      {"PUT /v1/agents", "GET, POST"},
      {"DELETE /v1/networks", "GET, POST"},
      {"POST /metrics", "GET"},
      {"POST " + base + "/stream", "GET"},
  };
  for (const auto& [line, allowed] : wrong) {
    const auto space = line.find(' ');
    const auto r = request(line.substr(0, space), line.substr(space + 1), "{}", {{"Content-Type", "application/json"}});
    EXPECT_EQ(r.status, 405) << line;
    EXPECT_EQ(body(r)["error"]["code"], "method_not_allowed") << line;
    EXPECT_EQ(r.headers.at("Allow"), allowed) << line;
  }
  const auto stream = get(base + "/stream");
  EXPECT_EQ(stream.status, 426) << "a stream is a WebSocket upgrade, which the server answers";
  EXPECT_EQ(body(stream)["error"]["code"], "upgrade_required");
  EXPECT_EQ(request("GET", "/v1/agents/1 2").status, 400) << "not a valid target";
}

// A name's limit is in characters (65 two-byte ones are 130 bytes), and -0 is 0.
TEST_F(Router, NamesCountCharactersAndMinusZeroIsZero) {
  std::string name;
  for (int i = 0; i < 128; ++i) name += "\xc3\xa9";  // é
  const auto r = post("/v1/agents", {{"name", name},
                                     {"network", "navigation"},
                                     {"learner", "san-rl"},
                                     {"world", {{"kind", "sim"}, {"map", "paper"}}},
                                     {"params", {{"omega", -0.0}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(body(r)["name"], name);
  EXPECT_EQ(r.body.find("-0.0"), std::string::npos) << r.body;
  const auto base = agent_path(body(r)["id"].get<std::int64_t>());
  const auto p = put(base + "/priorities", {{"stay_safe", -0.0}});
  ASSERT_EQ(p.status, 200) << p.body;
  EXPECT_EQ(p.body.find("-0"), std::string::npos) << p.body;
  EXPECT_EQ(get(base + "/priorities").body.find("-0"), std::string::npos);
}

TEST_F(Router, APriorityChangeIsStoredAndStreamed) {
  const auto id = create_agent();
  const auto base = agent_path(id);
  sink_.clear();
  const auto r = put(base + "/priorities", {{"stay_safe", 1.1}});
  ASSERT_EQ(r.status, 200) << r.body;
  const json expected = {{"reach_target", 1.0}, {"stay_safe", 1.1}};
  EXPECT_EQ(body(r), expected) << "every goal, the unnamed ones kept";
  const auto frames = sink_.of(id, api::FrameKind::priorities);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].frame["type"], "priorities");
  EXPECT_EQ(frames[0].frame["agent_id"], id);
  EXPECT_EQ(frames[0].frame["priorities"], expected);
  EXPECT_TRUE(frames[0].frame["wall_time"].is_number());
  EXPECT_EQ(sink_.all().size(), 1U) << "nothing else";
  EXPECT_EQ(body(get(base + "/priorities")), expected);
  EXPECT_EQ(body(get(base))["priorities"], expected);
  // The policy follows at once, with no training: in {Enemy} the safer goal wins.
  const auto policy = body(get(base + "/policy"));
  bool found = false;
  for (const auto& p : policy["policy"]) {
    if (p["state"] != json::array({"Enemy"})) continue;
    found = true;
    EXPECT_EQ(p["module"], "Hide");
  }
  EXPECT_TRUE(found) << policy;
}

// A run through the router: queued by its POST, executed when the test drains the executor;
// the sink sees the run's status changes around its episodes, and what it saw is stored.
TEST_F(Router, ARunStreamsItsEpisodesAndIsReadBack) {
  const auto id = create_agent();
  const auto base = agent_path(id);
  sink_.clear();
  const auto started = post(base + "/runs", {{"mode", "train"}, {"episodes", 4}});
  ASSERT_EQ(started.status, 202) << started.body;
  const auto run = body(started);
  const auto run_id = run["id"].get<std::int64_t>();
  const auto run_path = base + "/runs/" + std::to_string(run_id);
  EXPECT_EQ(run["status"], "queued");
  EXPECT_EQ(run["episodes"], 4);
  EXPECT_EQ(body(get(run_path))["status"], "queued");
  EXPECT_EQ(body(get(base))["run"]["id"], run_id);
  EXPECT_EQ(body(get("/v1/health"))["active_runs"], 1);
  const auto second = post(base + "/runs", {{"mode", "train"}, {"episodes", 1}});
  EXPECT_EQ(second.status, 409) << "one run per agent";
  EXPECT_EQ(body(second)["error"]["code"], "conflict");
  ASSERT_EQ(executor_.pending(), 1U);

  EXPECT_EQ(executor_.drain(), 1);
  const auto finished = body(get(run_path));
  EXPECT_EQ(finished["status"], "completed");
  EXPECT_EQ(finished["completed"], 4);
  EXPECT_FALSE(finished["finished_at"].get<std::string>().empty());
  EXPECT_TRUE(body(get(base))["run"].is_null());
  EXPECT_EQ(body(get(base))["episodes"], 4);
  EXPECT_EQ(body(get("/v1/health"))["active_runs"], 0);

  // Run frames: queued, running, then the stored run at its end; each status change a barrier.
  const auto runs = sink_.of(id, api::FrameKind::run);
  ASSERT_GE(runs.size(), 3U);
  EXPECT_EQ(runs.front().frame["run"]["status"], "queued");
  EXPECT_EQ(runs[1].frame["run"]["status"], "running");
  EXPECT_EQ(runs.back().frame["run"], finished) << "the last run frame is the stored run";
  EXPECT_TRUE(runs.front().barrier && runs[1].barrier && runs.back().barrier);
  // Episode frames: one per episode, in order, before the run's end.
  const auto episodes = sink_.of(id, api::FrameKind::episode);
  ASSERT_EQ(episodes.size(), 4U);
  const auto stored = body(get(base + "/episodes?mode=train"));
  EXPECT_EQ(stored["total"], 4);
  ASSERT_EQ(stored["items"].size(), 4U);
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const auto& f = episodes[i].frame;
    const auto& e = stored["items"][i];
    EXPECT_EQ(f["type"], "episode");
    EXPECT_EQ(f["agent_id"], id);
    EXPECT_EQ(f["episode"], i);
    EXPECT_EQ(f["run_id"], run_id);
    EXPECT_EQ(f["mode"], "train");
    EXPECT_EQ(e["index"], i);
    EXPECT_EQ(f["reward"], e["reward"]) << "the frame reports the stored episode";
    EXPECT_EQ(f["outcome"], e["outcome"]);
    EXPECT_EQ(f["duration"], e["duration"]);
    EXPECT_EQ(f["components"], e["components"]);
    EXPECT_EQ(e["priorities"], json({{"reach_target", 1.0}, {"stay_safe", 1.0}}));
  }
  const auto& all = sink_.all();
  std::size_t last_episode = 0, end = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].kind == api::FrameKind::episode) last_episode = i;
    if (all[i].kind == api::FrameKind::run && all[i].frame["run"]["status"] == "completed") end = i;
  }
  EXPECT_LT(last_episode, end) << "the episodes come before the run's end";
  // Decisions and ticks, every one (the sink wants them all), of the run's episodes.
  const auto decisions = sink_.of(id, api::FrameKind::decision), ticks = sink_.of(id, api::FrameKind::tick);
  ASSERT_FALSE(decisions.empty());
  ASSERT_FALSE(ticks.empty());
  std::set<std::string> modules;
  std::int64_t decided = 0;
  for (const auto& d : decisions) modules.insert(d.frame["module"].get<std::string>());
  for (const auto& e : stored["items"]) decided += e["decisions"].get<std::int64_t>();
  EXPECT_EQ(static_cast<std::int64_t>(decisions.size()), decided) << "one frame per decision";
  for (const auto& m : modules) EXPECT_TRUE(m == "GoToTarget" || m == "Hide") << m;
  EXPECT_TRUE(ticks.front().frame["pose"].contains("x"));
  EXPECT_EQ(ticks.back().frame["episode"], 3);
  EXPECT_FALSE(body(get(base + "/qtable"))["entries"].empty()) << "it learnt";
  EXPECT_EQ(body(get(base + "/episodes?mode=test"))["total"], 0);
  const auto listed = body(get(base + "/runs"));
  EXPECT_EQ(listed["total"], 1);
  EXPECT_EQ(listed["items"][0], finished);
}

// The same seed and the same runs give the same episodes: an agent is a function of them.
TEST_F(Router, TwoAgentsOfOneSeedRunTheSameEpisodes) {
  const auto a = create_agent(), b = create_agent();
  for (auto id : {a, b}) ASSERT_EQ(post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 6}}).status, 202);
  EXPECT_EQ(executor_.drain(), 2);
  auto episodes = [&](std::int64_t id) {
    auto items = body(get(agent_path(id) + "/episodes"))["items"];
    for (auto& e : items) e.erase("run_id");  // the runs differ; what ran in them must not
    return items;
  };
  ASSERT_EQ(episodes(a).size(), 6U);
  EXPECT_EQ(episodes(a), episodes(b));
  EXPECT_EQ(body(get(agent_path(a) + "/qtable"))["entries"], body(get(agent_path(b) + "/qtable"))["entries"]);
}

TEST_F(Router, AQueuedRunIsCancelledAtOnce) {
  const auto id = create_agent();
  const auto base = agent_path(id);
  const auto run = body(post(base + "/runs", {{"mode", "train"}, {"episodes", 5}}));
  const auto run_path = base + "/runs/" + std::to_string(run["id"].get<std::int64_t>());
  sink_.clear();
  const auto cancelled = request("DELETE", run_path);
  EXPECT_EQ(cancelled.status, 202);
  EXPECT_EQ(body(cancelled)["status"], "cancelled");
  const auto runs = sink_.of(id, api::FrameKind::run);
  ASSERT_EQ(runs.size(), 1U);
  EXPECT_EQ(runs[0].frame["run"]["status"], "cancelled");
  EXPECT_TRUE(body(get(base))["run"].is_null()) << "the agent is free at once";
  EXPECT_EQ(executor_.drain(), 1);
  EXPECT_EQ(body(get(run_path))["status"], "cancelled") << "the worker found it gone";
  EXPECT_EQ(body(get(base))["episodes"], 0);
  EXPECT_EQ(sink_.of(id, api::FrameKind::episode).size(), 0U);
  EXPECT_EQ(request("DELETE", run_path).status, 202) << "cancelling a finished run changes nothing";
}

TEST_F(Router, TheDashboardIsServedRevalidatedAndReadOnly) {
  options_.web = [](std::string_view name) -> std::optional<api::WebFile> {
    if (name == "index.html") return api::WebFile{"text/html; charset=utf-8", "<!doctype html><html>sanrl</html>"};
    return std::nullopt;
  };
  const auto page = get("/");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(page.body, "<!doctype html><html>sanrl</html>");
  EXPECT_EQ(get("/index.html").body, page.body);
  EXPECT_NE(page.headers.at("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  const auto etag = page.headers.at("ETag");
  const auto again = request("GET", "/", "", {{"If-None-Match", etag}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(request("GET", "/", "", {{"If-None-Match", "\"other\""}}).status, 200);
  const auto posted = request("POST", "/", "{}", {{"Content-Type", "application/json"}});
  EXPECT_EQ(posted.status, 405);
  EXPECT_EQ(posted.headers.at("Allow"), "GET, HEAD");
  EXPECT_EQ(get("/app.css").status, 404) << "a file the bundle lacks";
  EXPECT_EQ(get("/app.jsx").status, 404);
}

TEST_F(Router, RequestsAreCountedByRouteAndStatus) {
  (void)create_agent();
  (void)get("/v1/agents/999");
  (void)get("/v1/nothing");
  const auto metrics = get("/metrics");
  ASSERT_EQ(metrics.status, 200);
  EXPECT_EQ(metrics.content_type, "text/plain; version=0.0.4; charset=utf-8");
  for (const char* line : {"sanrl_http_requests_total{route=\"/v1/agents\",status=\"201\"} 1",
                           "sanrl_http_requests_total{route=\"/v1/agents/{id}\",status=\"404\"} 1",
                           "sanrl_http_requests_total{route=\"unmatched\",status=\"404\"} 1"})
    EXPECT_NE(metrics.body.find(line), std::string::npos) << line << "\n" << metrics.body;
}

// The kinds of world are a registry: a host given only the built-in ones (sim, symbolic)
// refuses a robot world by its kind, naming the kinds it has, and stores nothing.
TEST(WorldKinds, AHostKnowsOnlyTheKindsItIsGiven) {
  sanrl::test::TempDir dir;
  auto store = storage::open_store(dir.path() + "/sanrl.db");
  QueuedExecutor executor;
  RecordingSink sink;
  api::Metrics metrics;
  api::AgentHost host(*store, executor, sink, metrics);
  host.start();
  api::Request r{"POST", "/v1/agents", "application/json", "", "",
                 R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9"}})"};
  const auto refused = api::handle_request(r, host, metrics, {});
  EXPECT_EQ(refused.status, 400) << refused.body;
  const auto error = json::parse(refused.body)["error"];
  EXPECT_EQ(error["path"], "world.kind");
  EXPECT_EQ(error["message"], "expected \"sim\" or \"symbolic\"");
  EXPECT_TRUE(store->agents().empty());
  r.body = R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"}})";
  EXPECT_EQ(api::handle_request(r, host, metrics, {}).status, 201) << "the built-in kinds are there";
}

// A store that takes its time over a priority change, as a loaded disk does: the window in
// which two changes of one agent could interleave is wide open.
class SlowPriorityStore final : public storage::Store {
 public:
  explicit SlowPriorityStore(std::unique_ptr<storage::Store> inner) : inner_(std::move(inner)) {}
  StoredPriorities set_priorities(std::int64_t agent_id, const json& changed) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return inner_->set_priorities(agent_id, changed);
  }
  int schema_version() override { return inner_->schema_version(); }
  bool put_network(const storage::NamedDocument& d) override { return inner_->put_network(d); }
  Replaced replace_network(const storage::NamedDocument& d) override { return inner_->replace_network(d); }
  std::optional<storage::NamedDocument> network(const std::string& n) override { return inner_->network(n); }
  std::vector<storage::NamedDocument> networks() override { return inner_->networks(); }
  bool put_map(const storage::NamedDocument& d) override { return inner_->put_map(d); }
  std::optional<storage::NamedDocument> map(const std::string& n) override { return inner_->map(n); }
  std::vector<storage::NamedDocument> maps() override { return inner_->maps(); }
  storage::AgentRecord create_agent(storage::AgentRecord a) override { return inner_->create_agent(std::move(a)); }
  std::optional<storage::AgentRecord> agent(std::int64_t id) override { return inner_->agent(id); }
  std::vector<storage::AgentRecord> agents() override { return inner_->agents(); }
  bool delete_agent(std::int64_t id) override { return inner_->delete_agent(id); }
  std::int64_t set_world(std::int64_t id, const json& w) override { return inner_->set_world(id, w); }
  std::vector<storage::QValueRecord> q_values(std::int64_t id) override { return inner_->q_values(id); }
  void record_episode(const storage::EpisodeRecord& e, const std::vector<storage::QValueRecord>& q) override {
    inner_->record_episode(e, q);
  }
  void record_episodes(std::span<const EpisodeWrite> episodes) override { inner_->record_episodes(episodes); }
  std::vector<storage::EpisodeRecord> episodes(std::int64_t id, std::optional<storage::RunMode> m, std::int64_t o,
                                               std::int64_t l) override {
    return inner_->episodes(id, m, o, l);
  }
  std::int64_t episode_count(std::int64_t id, std::optional<storage::RunMode> m) override {
    return inner_->episode_count(id, m);
  }
  storage::RunRecord create_run(storage::RunRecord r) override { return inner_->create_run(std::move(r)); }
  std::optional<storage::RunRecord> run(std::int64_t a, std::int64_t r) override { return inner_->run(a, r); }
  std::vector<storage::RunRecord> runs(std::int64_t a, std::int64_t o, std::int64_t l) override {
    return inner_->runs(a, o, l);
  }
  std::int64_t run_count(std::int64_t a) override { return inner_->run_count(a); }
  void set_run_status(std::int64_t r, storage::RunStatus s, const std::string& e) override {
    inner_->set_run_status(r, s, e);
  }
  int interrupt_unfinished_runs() override { return inner_->interrupt_unfinished_runs(); }
  void request_cancel(std::int64_t run_id) override { inner_->request_cancel(run_id); }
  std::string integrity_check() override { return inner_->integrity_check(); }

 private:
  std::unique_ptr<storage::Store> inner_;
};

// Two users change different goals of one agent at the same moment, again and again: each
// change holds (none is lost to the other's read of the old set), and the last priorities
// frame is what is stored, so a dashboard's sliders end where the agent is.
TEST(ConcurrentChanges, PriorityChangesAllHoldAndTheirFramesEndAtTheStoredSet) {
  sanrl::test::TempDir dir;
  SlowPriorityStore store(storage::open_store(dir.path() + "/sanrl.db"));
  QueuedExecutor executor;
  RecordingSink sink;
  api::Metrics metrics;
  api::AgentHost host(store, executor, sink, metrics);
  host.start();
  auto send = [&](const std::string& method, const std::string& target, const json& body) {
    return api::handle_request({method, target, "application/json", "", "", body.is_null() ? "" : body.dump()}, host,
                               metrics, {});
  };
  const auto created = send("POST", "/v1/agents", k_agent);
  ASSERT_EQ(created.status, 201) << created.body;
  const auto id = json::parse(created.body)["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  constexpr int k_changes = 100;
  auto change = [&](const char* goal) {
    for (int i = 1; i <= k_changes; ++i) {
      const auto r = send("PUT", base + "/priorities", {{goal, 1.0 + i / 1000.0}});
      if (r.status != 200) ADD_FAILURE() << goal << " " << i << ": " << r.body;
    }
  };
  std::thread a(change, "reach_target"), b(change, "stay_safe");
  a.join();
  b.join();
  const json expected = {{"reach_target", 1.0 + k_changes / 1000.0}, {"stay_safe", 1.0 + k_changes / 1000.0}};
  EXPECT_EQ(json::parse(send("GET", base + "/priorities", nullptr).body), expected);
  EXPECT_EQ(store.agent(id)->priorities, expected) << "as stored";
  const auto frames = sink.of(id, api::FrameKind::priorities);
  ASSERT_EQ(frames.size(), 2U * k_changes);
  EXPECT_EQ(frames.back().frame["priorities"], expected) << "the last frame is the stored set";
  // Each goal only ever rises: a frame (a stored set, in the order stored) never carries a
  // goal back to a value another change had already moved it past.
  double rt = 0, ss = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const auto& p = frames[k].frame["priorities"];
    EXPECT_GE(p["reach_target"].get<double>(), rt) << "frame " << k << ": " << p;
    EXPECT_GE(p["stay_safe"].get<double>(), ss) << "frame " << k << ": " << p;
    rt = p["reach_target"].get<double>();
    ss = p["stay_safe"].get<double>();
  }
}

}  // namespace
