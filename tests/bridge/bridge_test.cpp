// The robot bridge as a user meets it: a real sanrld whose agent's world is a robot behind
// rosbridge, either sanrl-simbot (a separate process) or a robot this test plays itself
// (a rosbridge server in the test, so it can misbehave on cue).
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <boost/asio.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "robot_bridge/rosbridge.hpp"
#include "robot_bridge/rosbridge_server.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/postgres.hpp"
#include "tests/support/process.hpp"

namespace sanrl::test {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::int64_t create_agent(const Daemon& d, const json& world, std::uint64_t seed = 7) {
  const auto r = d.post("/v1/agents", {{"network", "navigation"}, {"learner", "san-rl"}, {"world", world}, {"seed", seed}});
  if (r.status != 201) throw std::runtime_error("create agent: " + r.body);
  return r.json()["id"].get<std::int64_t>();
}

json wait_run(const Daemon& d, std::int64_t agent, std::int64_t run, std::chrono::seconds timeout = 120s) {
  return d.wait_run(agent, run, timeout);
}

std::string link_state(const Daemon& d, std::int64_t agent) {
  const auto a = d.get("/v1/agents/" + std::to_string(agent)).json();
  return a["link"].is_null() ? "none" : a["link"]["state"].get<std::string>();
}

// The value of a counter line in /metrics, 0 when absent.
double metric(const Daemon& d, const std::string& line_start) {
  const auto text = d.get("/metrics").body;
  const auto at = text.find(line_start + " ");
  return at == std::string::npos ? 0 : std::stod(text.substr(at + line_start.size() + 1));
}

// The modules decided on in one episode, read off the stream until its episode frame; why
// the reading stopped short, if it did.
struct Watched {
  std::vector<std::string> modules;
  json episode;
  std::string short_of;
};

Watched watch_episode(StreamClient& stream, std::chrono::seconds timeout = 120s) {
  Watched w;
  const auto seen = stream.until(
      [&](const json& f) {
        if (f["type"] == "decision") w.modules.push_back(f["module"].get<std::string>());
        if (f["type"] == "episode") w.episode = f;
        return !w.episode.is_null();
      },
      timeout);
  if (!seen) w.short_of = seen.message();
  return w;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// ---- a robot the test plays: odometry on cue, every command recorded ----

class FakeRobot {
 public:
  struct Command {
    Clock::time_point at;
    double linear = 0, angular = 0;
  };

  FakeRobot() : server_(ioc_, "127.0.0.1", 0), timer_(ioc_) {
    server_.advertise("/odom", "nav_msgs/Odometry");
    server_.advertise("/sanrl/enemies", "geometry_msgs/PoseArray");
    server_.advertise("/sanrl/health", "std_msgs/Float32");
    server_.advertise("/battery", "sensor_msgs/BatteryState");
    server_.advertise("/docked", "std_msgs/Bool");
    server_.subscribe("/cmd_vel", "geometry_msgs/Twist", [this](const json& msg) {
      auto t = robot_bridge::parse_twist(msg);
      std::lock_guard lock(mutex_);
      commands_.push_back({Clock::now(), t ? t.value().linear : 99, t ? t.value().angular : 99});
    });
    server_.add_service("/sanrl/reset", [this](const json&) -> std::pair<bool, json> {
      ++resets_;
      return {true, json{{"success", true}, {"message", "ok"}}};
    });
    schedule();
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~FakeRobot() {
    ioc_.stop();
    thread_.join();
  }

  [[nodiscard]] std::string url() const { return "ws://127.0.0.1:" + std::to_string(server_.port()); }
  void publishing(bool on) { publishing_ = on; }
  void battery(bool on) { battery_ = on; }  // /battery (percentage 0.35) and /docked (true)
  void send_raw(const std::string& text) {
    boost::asio::post(ioc_, [this, text] { server_.send_raw(text); });
  }
  std::vector<Command> commands() const {
    std::lock_guard lock(mutex_);
    return commands_;
  }
  [[nodiscard]] int resets() const { return resets_; }
  [[nodiscard]] bool moving_since(Clock::time_point t) const {
    for (const auto& c : commands())
      if (c.at >= t && (c.linear != 0 || c.angular != 0)) return true;
    return false;
  }

 private:
  void schedule() {
    timer_.expires_after(50ms);
    timer_.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      if (publishing_) {
        // A robot that stays at the start: every behaviour keeps commanding it.
        const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
        const robot_bridge::Stamp stamp{ns / 1'000'000'000, static_cast<std::uint32_t>(ns % 1'000'000'000)};
        server_.publish("/odom", robot_bridge::odometry_message({}, {}, stamp, robot_bridge::StampStyle::ros1, ++seq_));
        server_.publish("/sanrl/enemies", robot_bridge::pose_array_message({}, stamp, robot_bridge::StampStyle::ros1, seq_));
        server_.publish("/sanrl/health", robot_bridge::float32_message(1.0));
        if (battery_) {
          server_.publish("/battery", json{{"percentage", 0.35}, {"voltage", 11.1}, {"cell_voltage", {3.7, 3.7, 3.7}}});
          server_.publish("/docked", json{{"data", true}});
        }
      }
      schedule();
    });
  }

  boost::asio::io_context ioc_;
  robot_bridge::RosbridgeServer server_;
  boost::asio::steady_timer timer_;
  std::thread thread_;
  std::atomic<bool> publishing_{true}, battery_{true};
  std::atomic<int> resets_{0};
  std::uint32_t seq_ = 0;
  mutable std::mutex mutex_;
  std::vector<Command> commands_;
};

// ---- a robot whose skills are actions, played by the test: goals never finish by themselves,
// and every goal and cancel is recorded with when it arrived ----

class ActionRobot {
 public:
  // network: conditions "Ready" (true on /ready), modules "Work" and "Rest" (actions /work, /rest).
  ActionRobot() : server_(ioc_, "127.0.0.1", 0), timer_(ioc_) {
    server_.advertise("/ready", "std_msgs/Bool");
    for (const char* action : {"/work", "/rest"}) {
      robot_bridge::RosbridgeServer::ActionHandlers h;
      h.on_goal = [this](const robot_bridge::RosbridgeServer::GoalPtr& g) {
        std::lock_guard lock(mutex_);
        goals_.push_back({Clock::now(), g->action()});
        running_.push_back(g);
      };
      h.on_cancel = [this](const robot_bridge::RosbridgeServer::GoalPtr& g) {
        {
          std::lock_guard lock(mutex_);
          cancels_.push_back({Clock::now(), g->action()});
        }
        g->finish(robot_bridge::GoalStatus::canceled, json::object());
      };
      server_.add_action(action, "example_msgs/action/Task", std::move(h));
    }
    server_.add_service("/sanrl/reset", [](const json&) -> std::pair<bool, json> { return {true, json::object()}; });
    schedule();
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~ActionRobot() {
    ioc_.stop();
    thread_.join();
  }
  struct Event {
    Clock::time_point at;
    std::string action;
  };
  [[nodiscard]] std::string url() const { return "ws://127.0.0.1:" + std::to_string(server_.port()); }
  void publishing(bool on) { publishing_ = on; }
  [[nodiscard]] std::vector<Event> goals() const {
    std::lock_guard lock(mutex_);
    return goals_;
  }
  [[nodiscard]] std::vector<Event> cancels() const {
    std::lock_guard lock(mutex_);
    return cancels_;
  }
  // The first cancel after t, if any.
  [[nodiscard]] std::optional<Clock::time_point> cancelled_after(Clock::time_point t) const {
    for (const auto& c : cancels())
      if (c.at >= t) return c.at;
    return std::nullopt;
  }
  [[nodiscard]] bool goal_since(Clock::time_point t) const {
    for (const auto& g : goals())
      if (g.at >= t) return true;
    return false;
  }
  static json network() {
    return json::parse(R"({"name": "chores", "conditions": ["Ready", "Done"],
      "modules": [{"name": "Work", "pre": ["Ready"], "add": ["Done"]}, {"name": "Rest", "pre": [], "add": ["Ready"]}],
      "goals": [{"name": "done", "literal": "Done"}]})");
  }
  json world(double horizon = 600) const {
    return {{"kind", "robot"}, {"url", url()}, {"horizon", horizon}, {"tick", 0.05},
            {"conditions", {{{"name", "Ready"}, {"topic", "/ready"}, {"type", "std_msgs/Bool"}, {"max_age", 0.3}},
                            {{"name", "Done"}, {"topic", "/ready"}, {"type", "std_msgs/Bool"}, {"predicate", {{"equals", false}}}}}},
            {"modules", {{{"name", "Work"}, {"action", "/work"}, {"action_type", "example_msgs/Task"}},
                         {{"name", "Rest"}, {"action", "/rest"}, {"action_type", "example_msgs/action/Task"}}}}};
  }

 private:
  void schedule() {
    timer_.expires_after(20ms);
    timer_.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      if (publishing_) server_.publish("/ready", json{{"data", true}});
      schedule();
    });
  }
  boost::asio::io_context ioc_;
  robot_bridge::RosbridgeServer server_;
  boost::asio::steady_timer timer_;
  std::thread thread_;
  std::atomic<bool> publishing_{true};
  mutable std::mutex mutex_;
  std::vector<Event> goals_, cancels_;
  std::vector<robot_bridge::RosbridgeServer::GoalPtr> running_;
};

// ---- a robot whose skills are the other kinds, played by the test: a ROS 1 actionlib server
// (/move_base over its five topics), a service (/lights/switch_on, std_srvs/Trigger) and a
// topic (/sweeper/command, std_msgs/String) whose effect shows on /clean ----

class ErrandRobot {
 public:
  ErrandRobot() : server_(ioc_, "127.0.0.1", 0), timer_(ioc_) {
    for (const char* t : {"/at_desk", "/lit", "/clean"}) server_.advertise(t, "std_msgs/Bool");
    server_.advertise("/clock", "rosgraph_msgs/Clock");
    server_.advertise("/move_base/status", "actionlib_msgs/GoalStatusArray");
    server_.advertise("/move_base/feedback", "move_base_msgs/MoveBaseActionFeedback");
    server_.advertise("/move_base/result", "move_base_msgs/MoveBaseActionResult");
    server_.subscribe("/move_base/goal", "move_base_msgs/MoveBaseActionGoal", [this](const json& msg) {
      std::lock_guard lock(mutex_);
      goals_.push_back({Clock::now(), msg});
      moving_ = msg["goal_id"]["id"].get<std::string>();
      arrive_at_ = Clock::now() + 150ms;
    });
    server_.subscribe("/move_base/cancel", "actionlib_msgs/GoalID", [this](const json& msg) {
      std::lock_guard lock(mutex_);
      cancels_.push_back({Clock::now(), msg});
      if (msg["id"] == moving_) {
        result(moving_, 2);  // PREEMPTED
        moving_.clear();
      }
    });
    server_.subscribe("/sweeper/command", "std_msgs/String", [this](const json& msg) {
      std::lock_guard lock(mutex_);
      sweeps_.push_back({Clock::now(), msg});
      if (msg["data"] == "sweep" && lit_ && sweeping_works_) clean_at_ = Clock::now() + 150ms;
      if (msg["data"] == "stop") clean_at_.reset();
    });
    server_.subscribe("/cmd_vel", "geometry_msgs/Twist", [this](const json& msg) {
      std::lock_guard lock(mutex_);
      twists_.push_back({Clock::now(), msg});
    });
    server_.add_service("/lights/switch_on", [this](const json& args) -> std::pair<bool, json> {
      std::lock_guard lock(mutex_);
      calls_.push_back({Clock::now(), args});
      if (!at_desk_) return {true, {{"success", false}, {"message", "no switch within reach"}}};
      lit_ = true;
      return {true, {{"success", true}, {"message", "on"}}};
    });
    server_.add_service("/sanrl/reset", [this](const json&) -> std::pair<bool, json> {
      std::lock_guard lock(mutex_);
      at_desk_ = lit_ = clean_ = false;
      return {true, json::object()};
    });
    schedule();
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~ErrandRobot() {
    ioc_.stop();
    thread_.join();
  }
  struct Heard {
    Clock::time_point at;
    json msg;
  };
  [[nodiscard]] std::string url() const { return "ws://127.0.0.1:" + std::to_string(server_.port()); }
  // Off: the condition topics go quiet (the clock goes on).
  void publishing(bool on) {
    std::lock_guard lock(mutex_);
    publishing_ = on;
  }
  // The robot drops its clients, as a crashed rosbridge would.
  void drop() {
    boost::asio::post(ioc_, [this] { server_.drop_clients(); });
  }
  // Off: move_base never arrives, or sweeping never cleans (the module runs until cancelled).
  void working(bool moving, bool sweeping) {
    std::lock_guard lock(mutex_);
    moving_works_ = moving;
    sweeping_works_ = sweeping;
  }
#define SANRL_HEARD(name)                          \
  [[nodiscard]] std::vector<Heard> name() const { \
    std::lock_guard lock(mutex_);                 \
    return name##_;                               \
  }
  SANRL_HEARD(goals)
  SANRL_HEARD(cancels)
  SANRL_HEARD(sweeps)
  SANRL_HEARD(calls)
  SANRL_HEARD(twists)
#undef SANRL_HEARD
  // The first message of list after t.
  static std::optional<Heard> after(const std::vector<Heard>& list, Clock::time_point t) {
    for (const auto& h : list)
      if (h.at >= t) return h;
    return std::nullopt;
  }

  static json network() {
    return json::parse(R"({"name": "errands", "conditions": ["AtDesk", "Lit", "Clean"],
      "modules": [{"name": "GoToDesk", "pre": ["!AtDesk"], "add": ["AtDesk"]},
                  {"name": "SwitchOn", "pre": ["AtDesk", "!Lit"], "add": ["Lit"]},
                  {"name": "Sweep", "pre": ["Lit", "!Clean"], "add": ["Clean"]}],
      "goals": [{"name": "clean", "literal": "Clean"}]})");
  }
  json world(double horizon = 60) const {
    const auto bool_topic = [](const char* name, const char* topic) {
      return json{{"name", name}, {"topic", topic}, {"type", "std_msgs/msg/Bool"}, {"max_age", 0.5}};
    };
    return {{"kind", "robot"}, {"url", url()}, {"horizon", horizon}, {"tick", 0.05}, {"clock", "/clock"}, {"cmd_vel", "/cmd_vel"},
            {"conditions", {bool_topic("AtDesk", "/at_desk"), bool_topic("Lit", "/lit"), bool_topic("Clean", "/clean")}},
            {"modules",
             {{{"name", "GoToDesk"}, {"kind", "actionlib"}, {"action", "/move_base"}, {"action_type", "move_base_msgs/MoveBaseAction"},
               {"goal", {{"target_pose", {{"header", {{"frame_id", "map"}}}, {"pose", {{"position", {{"x", 2.0}, {"y", 1.0}}}}}}}}}},
              {{"name", "SwitchOn"}, {"kind", "service"}, {"service", "/lights/switch_on"}, {"request", json::object()}},
              {{"name", "Sweep"}, {"kind", "topic"}, {"topic", "/sweeper/command"}, {"type", "std_msgs/String"},
               {"message", {{"data", "sweep"}}}, {"until", "Clean"}, {"stop", {{"data", "stop"}}}}}}};
  }

 private:
  // Under mutex_.
  void result(const std::string& id, int status) {
    server_.publish("/move_base/result", {{"header", {{"seq", 0}}},
                                          {"status", {{"goal_id", {{"id", id}}}, {"status", status}, {"text", ""}}},
                                          {"result", json::object()}});
  }
  void schedule() {
    timer_.expires_after(20ms);
    timer_.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      {
        std::lock_guard lock(mutex_);
        const auto now = Clock::now();
        if (!moving_.empty()) {
          server_.publish("/move_base/status", {{"status_list", {{{"goal_id", {{"id", moving_}}}, {"status", 1}}}}});
          server_.publish("/move_base/feedback", {{"status", {{"goal_id", {{"id", moving_}}}, {"status", 1}}},
                                                  {"feedback", {{"base_position", json::object()}}}});
          if (moving_works_ && now >= arrive_at_) {
            at_desk_ = true;
            result(moving_, 3);  // SUCCEEDED
            moving_.clear();
          }
        }
        if (clean_at_ && now >= *clean_at_) {
          clean_ = true;
          clean_at_.reset();
        }
        // ROS 1's time: secs and nsecs.
        const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now - born_).count();
        server_.publish("/clock", {{"clock", {{"secs", ns / 1'000'000'000}, {"nsecs", ns % 1'000'000'000}}}});
        if (publishing_) {
          server_.publish("/at_desk", {{"data", at_desk_}});
          server_.publish("/lit", {{"data", lit_}});
          server_.publish("/clean", {{"data", clean_}});
        }
      }
      schedule();
    });
  }
  boost::asio::io_context ioc_;
  robot_bridge::RosbridgeServer server_;
  boost::asio::steady_timer timer_;
  std::thread thread_;
  mutable std::mutex mutex_;
  bool at_desk_ = false, lit_ = false, clean_ = false, moving_works_ = true, sweeping_works_ = true, publishing_ = true;
  std::string moving_;
  Clock::time_point arrive_at_{};
  std::optional<Clock::time_point> clean_at_;
  Clock::time_point born_ = Clock::now();
  std::vector<Heard> goals_, cancels_, sweeps_, calls_, twists_;
};

// A network whose modules are a ROS 1 actionlib action, a service and a topic publish runs on
// the robot: each skill is used in turn as its preconditions come true (the goal's template
// reaching move_base, the service's response, the sweep until /clean), the episode achieves its
// goal, and the stream shows each module's kind and state. A cancelled run stops each at the
// robot: the actionlib goal cancelled on /move_base/cancel, the topic module's stop message, and
// the zero Twist on the world's cmd_vel, each timed.
TEST(Bridge, ActionlibServiceAndTopicModulesRunAndStopAtTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  ErrandRobot robot;
  ASSERT_EQ(d.post("/v1/networks", ErrandRobot::network()).status, 201);
  const auto r = d.post("/v1/agents", {{"network", "errands"}, {"learner", "san-rl"}, {"world", robot.world()}});
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.json()["world"]["modules"][2]["until"], "Clean") << r.body;
  const auto id = r.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();

  StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202) << run.body;
  std::set<std::string> kinds;
  Watched w;
  const auto seen = stream.until(
      [&](const json& f) {
        if (f["type"] == "decision") w.modules.push_back(f["module"].get<std::string>());
        if (f["type"] == "tick" && f.contains("action") && f["action"].is_object())
          kinds.insert(f["action"]["kind"].get<std::string>() + " " + f["action"]["state"].get<std::string>());
        if (f["type"] == "episode") w.episode = f;
        return !w.episode.is_null();
      },
      60s);
  ASSERT_TRUE(seen) << seen.message() << "\n" << d.log();
  EXPECT_EQ(w.episode["outcome"], "achieved") << w.episode.dump();
  EXPECT_EQ(wait_run(d, id, run.json()["id"])["status"], "completed");
  std::vector<std::string> order;
  for (const auto& m : w.modules)
    if (order.empty() || order.back() != m) order.push_back(m);
  EXPECT_EQ(order, (std::vector<std::string>{"GoToDesk", "SwitchOn", "Sweep"})) << w.episode.dump();

  const auto goals = robot.goals();
  ASSERT_EQ(goals.size(), 1U);
  EXPECT_EQ(goals[0].msg["goal"]["target_pose"]["pose"]["position"]["x"], 2.0) << goals[0].msg.dump();
  EXPECT_TRUE(goals[0].msg["goal_id"]["id"].is_string());
  EXPECT_EQ(robot.calls().size(), 1U) << "called once it could succeed";
  ASSERT_TRUE(eventually([&] { return robot.sweeps().size() >= 2; }, 5s)) << "no stop message after the sweep";
  const auto sweeps = robot.sweeps();
  EXPECT_EQ(sweeps.front().msg["data"], "sweep");
  EXPECT_EQ(sweeps.back().msg["data"], "stop") << "its stop message once it completed";
  // (A topic module's finish is the episode's last tick, whose frame the episode's may overtake.)
  for (const char* k : {"actionlib accepted", "actionlib finished", "service finished", "topic accepted"})
    EXPECT_TRUE(kinds.count(k)) << k << " never shown; seen: " << json(kinds).dump();

  // Each stop at the robot, from a cancelled run: move_base never arrives this time.
  robot.working(false, true);
  auto since = Clock::now();
  run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202);
  ASSERT_TRUE(eventually([&] { return ErrandRobot::after(robot.goals(), since).has_value(); }, 10s)) << d.log();
  auto t = Clock::now();
  ASSERT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<std::int64_t>())).status, 202);
  std::optional<ErrandRobot::Heard> cancel, twist;
  EXPECT_TRUE(eventually([&] { return (cancel = ErrandRobot::after(robot.cancels(), t)).has_value(); }, 5s)) << d.log();
  EXPECT_TRUE(eventually([&] { return (twist = ErrandRobot::after(robot.twists(), t)).has_value(); }, 5s)) << d.log();
  if (cancel) {
    EXPECT_EQ(cancel->msg["id"], ErrandRobot::after(robot.goals(), since)->msg["goal_id"]["id"]);
    std::cout << "a cancelled run: actionlib cancel at the robot "
              << std::chrono::duration<double, std::milli>(cancel->at - t).count() << " ms after\n";
  }
  if (twist) {
    EXPECT_EQ(twist->msg["linear"]["x"], 0.0);
    std::cout << "a cancelled run: zero Twist at the robot " << std::chrono::duration<double, std::milli>(twist->at - t).count()
              << " ms after\n";
  }
  (void)d.wait_run(id, run.json()["id"].get<std::int64_t>(), 10s);

  // Sweeping never cleans: the cancel publishes the topic module's stop message.
  robot.working(true, false);
  since = Clock::now();
  run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202);
  ASSERT_TRUE(eventually([&] { return ErrandRobot::after(robot.sweeps(), since).has_value(); }, 10s)) << d.log();
  t = Clock::now();
  ASSERT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<std::int64_t>())).status, 202);
  std::optional<ErrandRobot::Heard> stop;
  EXPECT_TRUE(eventually([&] {
    stop = ErrandRobot::after(robot.sweeps(), t);
    return stop && stop->msg["data"] == "stop";
  }, 5s)) << d.log();
  if (stop)
    std::cout << "a cancelled run: the topic module's stop message at the robot "
              << std::chrono::duration<double, std::milli>(stop->at - t).count() << " ms after\n";
  (void)d.wait_run(id, run.json()["id"].get<std::int64_t>(), 10s);

  // The link lost while it sweeps: the pause's stop message reaches the robot once it is back.
  since = Clock::now();
  run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202);
  ASSERT_TRUE(eventually([&] { return ErrandRobot::after(robot.sweeps(), since).has_value(); }, 10s)) << d.log();
  t = Clock::now();
  robot.drop();
  EXPECT_TRUE(eventually([&] {
    stop = ErrandRobot::after(robot.sweeps(), t);
    return stop && stop->msg["data"] == "stop";
  }, 10s)) << d.log();
  if (stop)
    std::cout << "the link lost: the topic module's stop message at the robot "
              << std::chrono::duration<double, std::milli>(stop->at - t).count() << " ms after\n";
  ASSERT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<std::int64_t>())).status, 202);
  (void)d.wait_run(id, run.json()["id"].get<std::int64_t>(), 10s);
}

// The stops of Bridge.EveryStopCancelsTheRunningGoalAtTheRobot for the other kinds: stale
// signals, the end of an episode and SIGTERM cancel a ROS 1 actionlib goal on <ns>/cancel, with
// the zero Twist on cmd_vel; the end of an episode and SIGTERM publish a topic module's stop
// message. Each timed from its trigger to the robot.
TEST(Bridge, EveryStopReachesAnActionlibGoalAndATopicModuleAtTheRobot) {
  TempDir dir;
  auto d = std::make_unique<Daemon>(dir.path() + "/sanrl.db");
  ErrandRobot robot;
  ASSERT_EQ(d->post("/v1/networks", ErrandRobot::network()).status, 201);
  const auto r = d->post("/v1/agents", {{"network", "errands"}, {"learner", "san-rl"}, {"world", robot.world()}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto id = r.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  const auto timed = [&](const char* what, auto heard, Clock::time_point trigger, const char* data = nullptr) {
    std::optional<ErrandRobot::Heard> h;
    EXPECT_TRUE(eventually([&] {
      for (const auto& m : heard())
        if (m.at >= trigger && (!data || m.msg["data"] == data)) {
          h = m;
          return true;
        }
      return false;
    }, 5s)) << what << "\n" << d->log();
    if (h) std::cout << what << ": at the robot " << std::chrono::duration<double, std::milli>(h->at - trigger).count() << " ms after\n";
  };
  const auto cancels = [&] { return robot.cancels(); };
  const auto twists = [&] { return robot.twists(); };
  const auto sweeps = [&] { return robot.sweeps(); };
  // Starts a test run and waits until list (goals or sweeps) hears from it.
  const auto running = [&](auto list) {
    const auto since = Clock::now();
    const auto run = d->post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
    if (run.status != 202) throw std::runtime_error("run: " + run.body);
    if (!eventually([&] { return ErrandRobot::after(list(), since).has_value(); }, 10s)) throw std::runtime_error(d->log());
    return run.json()["id"].get<std::int64_t>();
  };
  const auto goals = [&] { return robot.goals(); };

  robot.working(false, false);  // move_base never arrives; sweeping never cleans
  auto run = running(goals);
  auto t = Clock::now();
  robot.publishing(false);  // the conditions go stale (max_age 0.5 s)
  timed("stale signals: actionlib cancel", cancels, t);
  timed("stale signals: zero Twist", twists, t);
  robot.publishing(true);
  ASSERT_EQ(d->request("DELETE", base + "/runs/" + std::to_string(run)).status, 202);
  (void)d->wait_run(id, run, 10s);

  ASSERT_EQ(d->put(base + "/world", robot.world(0.5)).status, 200);
  run = running(goals);
  t = Clock::now();
  timed("the end of an episode (horizon 0.5 s): actionlib cancel", cancels, t);
  EXPECT_EQ(d->wait_run(id, run, 10s)["status"], "completed");

  robot.working(true, false);  // to the desk, lights on, then a sweep that never ends
  ASSERT_TRUE(eventually([&] { return d->put(base + "/world", robot.world(1.0)).status == 200; }, 5s));
  run = running(sweeps);
  t = Clock::now();
  timed("the end of an episode (horizon 1 s): the topic module's stop", sweeps, t, "stop");
  EXPECT_EQ(d->wait_run(id, run, 10s)["status"], "completed");

  ASSERT_TRUE(eventually([&] { return d->put(base + "/world", robot.world()).status == 200; }, 5s));
  run = running(sweeps);
  t = Clock::now();
  d->signal(SIGTERM);
  timed("SIGTERM: the topic module's stop", sweeps, t, "stop");
  EXPECT_EQ(d->wait(10s), 0) << d->log();

  robot.working(false, false);
  d = std::make_unique<Daemon>(dir.path() + "/sanrl.db");
  run = running(goals);
  t = Clock::now();
  d->signal(SIGTERM);
  timed("SIGTERM: actionlib cancel", cancels, t);
  timed("SIGTERM: zero Twist", twists, t);
  EXPECT_EQ(d->wait(10s), 0) << d->log();
}

// Every stop condition cancels the running goal at the robot: a cancelled run, stale signals,
// the end of an episode, the world changing, the agent deleted, SIGTERM. Each is timed from the
// trigger to the cancel arriving (printed; the bound is the safety limit, not a benchmark).
TEST(Bridge, EveryStopCancelsTheRunningGoalAtTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  ActionRobot robot;
  ASSERT_EQ(d.post("/v1/networks", ActionRobot::network()).status, 201);
  const auto make = [&](const json& world) {
    const auto r = d.post("/v1/agents", {{"network", "chores"}, {"learner", "san-rl"}, {"world", world}});
    if (r.status != 201) throw std::runtime_error("create: " + r.body);
    const auto id = r.json()["id"].get<std::int64_t>();
    if (!eventually([&] { return link_state(d, id) == "connected"; }, 10s)) throw std::runtime_error(d.log());
    return id;
  };
  // Starts a test run and waits for its first goal at the robot; returns the run's id.
  const auto working = [&](std::int64_t id, int episodes = 1) {
    const auto since = Clock::now();
    const auto run = d.post("/v1/agents/" + std::to_string(id) + "/runs", {{"mode", "test"}, {"episodes", episodes}});
    if (run.status != 202) throw std::runtime_error("run: " + run.body);
    if (!eventually([&] { return robot.goal_since(since); }, 10s)) throw std::runtime_error("no goal\n" + d.log());
    return run.json()["id"].get<std::int64_t>();
  };
  const auto timed = [&](const char* what, Clock::time_point trigger) {
    std::optional<Clock::time_point> at;
    EXPECT_TRUE(eventually([&] { return (at = robot.cancelled_after(trigger)).has_value(); }, 5s)) << what << "\n" << d.log();
    if (at) std::cout << what << ": cancel at the robot " << std::chrono::duration<double, std::milli>(*at - trigger).count() << " ms after\n";
  };

  auto id = make(robot.world());
  auto run = working(id);
  auto t = Clock::now();
  ASSERT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id) + "/runs/" + std::to_string(run)).status, 202);
  timed("a cancelled run", t);

  run = working(id);
  t = Clock::now();
  robot.publishing(false);  // /ready goes stale (max_age 0.3 s)
  timed("stale signals", t);
  robot.publishing(true);
  EXPECT_TRUE(eventually([&] { return robot.goal_since(Clock::now() - 50ms); }, 5s)) << "decided again once fresh";
  ASSERT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id) + "/runs/" + std::to_string(run)).status, 202);
  (void)d.wait_run(id, run, 10s);

  t = Clock::now();
  ASSERT_EQ(d.put("/v1/agents/" + std::to_string(id) + "/world", robot.world(0.5)).status, 200);
  run = working(id);
  t = Clock::now();
  timed("the end of an episode (horizon 0.5 s)", t);
  EXPECT_EQ(d.wait_run(id, run, 10s)["status"], "completed");

  // The world is not changed, nor the agent deleted, under a run (409): cancelling it first is
  // what stops the robot, as above.
  ASSERT_TRUE(eventually([&] { return d.put("/v1/agents/" + std::to_string(id) + "/world", robot.world()).status == 200; }, 5s));
  run = working(id);
  EXPECT_EQ(d.put("/v1/agents/" + std::to_string(id) + "/world", robot.world(100)).status, 409);
  EXPECT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id)).status, 409);
  ASSERT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id) + "/runs/" + std::to_string(run)).status, 202);
  (void)d.wait_run(id, run, 10s);
  ASSERT_TRUE(eventually([&] { return d.request("DELETE", "/v1/agents/" + std::to_string(id)).status == 204; }, 5s));

  id = make(robot.world());
  run = working(id);
  t = Clock::now();
  d.signal(SIGTERM);
  timed("SIGTERM", t);
  EXPECT_EQ(d.wait(10s), 0) << d.log();
  // No goal was left running: the robot's goals never end by themselves, so each was cancelled.
  EXPECT_EQ(robot.cancels().size(), robot.goals().size());
}

// ---- end to end with sanrl-simbot ----

// Trained fast in the simulator, the same agent is then run on the robot: it hides at
// stay_safe 1.1 and drives straight through at reach_target 1.1, as it does in the simulator.
TEST(Bridge, APolicyTrainedInTheSimulatorBehavesTheSameOnTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  Simbot bot(dir.path() + "/simbot.log");
  const auto id = create_agent(d, {{"kind", "sim"}, {"map", "paper"}});
  const auto base = "/v1/agents/" + std::to_string(id);
  auto train = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 200}});
  ASSERT_EQ(train.status, 202) << train.body;
  ASSERT_EQ(wait_run(d, id, train.json()["id"])["status"], "completed");

  struct Setting {
    json priorities;
    const char* expect;  // the module chosen when the enemy is seen
  };
  const Setting settings[] = {{{{"reach_target", 1.0}, {"stay_safe", 1.1}}, "Hide"},
                              {{{"reach_target", 1.1}, {"stay_safe", 1.0}}, "GoToTarget"}};
  for (const auto& s : settings) {
    SCOPED_TRACE(s.priorities.dump());
    ASSERT_EQ(d.put(base + "/priorities", s.priorities).status, 200);
    // In the simulator.
    ASSERT_EQ(d.put(base + "/world", {{"kind", "sim"}, {"map", "paper"}}).status, 200);
    {
      StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0");
      auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
      ASSERT_EQ(run.status, 202) << run.body;
      const auto w = watch_episode(stream);
      ASSERT_FALSE(w.episode.is_null()) << "no episode in the simulator\n" << w.short_of;
      EXPECT_TRUE(contains(w.modules, s.expect)) << w.episode.dump();
      if (std::string(s.expect) == "GoToTarget") {
        EXPECT_FALSE(contains(w.modules, "Hide"));
      }
      wait_run(d, id, run.json()["id"]);
    }
    // On the robot.
    const auto put = d.put(base + "/world", {{"kind", "robot"}, {"url", bot.url()}});
    ASSERT_EQ(put.status, 200) << put.body;
    EXPECT_EQ(put.json()["world"]["kind"], "robot");
    EXPECT_EQ(put.json()["world"]["odom_timeout"], 0.5) << "settings shown with their defaults";
    ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
    StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0");
    auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
    ASSERT_EQ(run.status, 202) << run.body;
    const auto w = watch_episode(stream);
    ASSERT_FALSE(w.episode.is_null()) << "no episode on the robot\n" << w.short_of << d.log();
    EXPECT_TRUE(contains(w.modules, s.expect)) << w.episode.dump();
    if (std::string(s.expect) == "GoToTarget") {
      EXPECT_FALSE(contains(w.modules, "Hide")) << "straight through";
    } else {
      EXPECT_NE(w.episode["outcome"], "dead") << "hiding keeps the robot alive";
    }
    const auto finished = wait_run(d, id, run.json()["id"]);
    EXPECT_EQ(finished["status"], "completed") << finished.dump();
    const auto episodes = d.get(base + "/episodes?mode=test").json();
    const auto& last = episodes["items"].back();
    EXPECT_TRUE(last["outcome"] == "reached" || last["outcome"] == "dead") << last.dump();
    if (std::string(s.expect) == "Hide") {
      EXPECT_EQ(last["outcome"], "reached") << last.dump();
    }
    EXPECT_GT(last["duration"].get<double>(), 5.0) << "real time on the robot";
  }
  EXPECT_EQ(d.get(base).json()["episodes"], 204) << "the robot episodes are stored like any other";
  EXPECT_GT(metric(d, "sanrl_bridge_command_latency_seconds_count"), 50);
}

// Any network on a robot: an office agent trained in the symbolic world moves onto sanrl-simbot
// serving that world as a robot ({"kind": "robot", "domain": "office"}: conditions from topics,
// modules as ROS 2 actions), and there chooses as in simulation and earns the same rewards.
struct Decided {
  std::map<std::string, std::map<std::string, std::size_t>> by_state;  // the modules chosen in each state, how often
  std::vector<double> rewards;
};

Decided run_test_episodes(const Daemon& d, std::int64_t id, int episodes) {
  const auto base = "/v1/agents/" + std::to_string(id);
  Decided out;
  StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0&tick_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", episodes}});
  if (run.status != 202) throw std::runtime_error("run: " + run.body);
  const auto run_id = run.json()["id"];
  const auto done = stream.until(
      [&](const json& f) {
        if (f["type"] == "decision") ++out.by_state[f["state"].dump()][f["module"].get<std::string>()];
        return f["type"] == "run" && f["run"]["id"] == run_id && f["run"]["status"] != "queued" &&
               f["run"]["status"] != "running";
      },
      180s);
  if (!done) throw std::runtime_error("stream: " + std::string(done.message()) + "\n" + d.log());
  const auto finished = d.wait_run(id, run_id, 60s);
  if (finished["status"] != "completed") throw std::runtime_error("run: " + finished.dump());
  const auto stored = d.get(base + "/episodes?mode=test&limit=100").json();
  for (const auto& e : stored["items"])
    if (e["run_id"] == run_id) out.rewards.push_back(e["reward"].get<double>());
  if (out.rewards.size() != static_cast<std::size_t>(episodes))
    throw std::runtime_error("episodes of run " + run_id.dump() + ": " + std::to_string(out.rewards.size()) + " of " +
                             std::to_string(episodes) + " stored");
  return out;
}

std::pair<double, double> mean_and_variance(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  return {m, s / static_cast<double>(v.size() - 1)};
}

TEST(Bridge, AnOfficeAgentTrainedInTheSymbolicWorldChoosesTheSameOnTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  Simbot bot(dir.path() + "/simbot.log", {"--domain", "office", "--time-scale", "10"});
  const auto r = d.post("/v1/agents", {{"network", "office"}, {"learner", "san-rl"}, {"seed", 11},
                                       {"world", {{"kind", "symbolic"}, {"domain", "office"}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto id = r.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  auto train = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 300}});
  ASSERT_EQ(train.status, 202) << train.body;
  ASSERT_EQ(wait_run(d, id, train.json()["id"])["status"], "completed");
  const auto sim = run_test_episodes(d, id, 40);

  const auto put = d.put(base + "/world", {{"kind", "robot"}, {"url", bot.url()}, {"domain", "office"}});
  ASSERT_EQ(put.status, 200) << put.body;
  const auto world = put.json()["world"];
  ASSERT_EQ(world["conditions"].size(), 10U) << "every condition bound by the simbot's naming";
  EXPECT_EQ(world["conditions"][0]["topic"], "/sanrl/conditions/AtMailroom");
  EXPECT_EQ(world["modules"][0]["action"], "/sanrl/modules/GoToMailroom");
  EXPECT_EQ(world["modules"][0]["action_type"], "sanrl_msgs/action/RunModule");
  EXPECT_EQ(world["clock"], "/clock");
  EXPECT_EQ(world["horizon"], 60.0) << "the domain's task";
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  const auto robot = run_test_episodes(d, id, 10);

  // The same module in the same state, wherever the simulation saw that state. A choice may
  // depend on the activation left from earlier decisions, so a rare one the simulation did not
  // make is allowed: at most one in ten.
  std::size_t shared = 0, same = 0;
  std::string differing;
  for (const auto& [state, modules] : robot.by_state) {
    auto in_sim = sim.by_state.find(state);
    if (in_sim == sim.by_state.end()) continue;
    for (const auto& [m, n] : modules) {
      shared += n;
      if (in_sim->second.contains(m)) same += n;
      else differing += "\n  in " + state + " the robot chose " + m + " (" + std::to_string(n) + "x)";
    }
  }
  EXPECT_GE(shared, 40U) << "decisions in states seen both in simulation and on the robot";
  EXPECT_GE(10 * same, 9 * shared) << same << " of " << shared << " decisions as in simulation" << differing;
  std::cout << same << " of " << shared << " robot decisions in shared states as in simulation" << differing << "\n";
  // Rewards within the noise: the difference of the means inside four standard errors.
  const auto [ms, vs] = mean_and_variance(sim.rewards);
  const auto [mr, vr] = mean_and_variance(robot.rewards);
  const double se = std::sqrt(vs / static_cast<double>(sim.rewards.size()) + vr / static_cast<double>(robot.rewards.size()));
  EXPECT_LT(std::abs(ms - mr), 4 * se + 0.01) << "simulation " << ms << " (var " << vs << "), robot " << mr << " (var " << vr << ")";
  const auto last = d.get(base + "/episodes?mode=test").json()["items"].back();
  EXPECT_GT(last["duration"].get<double>(), 5.0) << "the robot's time, from /clock: " << last.dump();
  EXPECT_NE(bot.log().find("sanrl-simbot"), std::string::npos);
}

// A robot world's bindings are checked as the daemon reads them: the document's shape is 400 and
// what the network needs of it 422, each naming the field; nothing is stored.
TEST(Bridge, BindingsAreCheckedNamingTheField) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const json office = {{"kind", "robot"}, {"url", "ws://127.0.0.1:9"}, {"domain", "office"}};
  const auto with = [&](const char* key, json value) {
    json w = office;
    w[key] = std::move(value);
    return w;
  };
  json no_domain = office;
  no_domain.erase("domain");
  no_domain["conditions"] = json::array();
  struct Case {
    json world;
    int status;
    std::string path;
  };
  const std::vector<Case> cases = {
      {with("domain", "kitchen"), 400, "world.domain"},
      {with("modules", {{{"name", "GoToOffice"}, {"action", "/go"}, {"action_type", 5}}}), 400, "world.modules[0].action_type"},
      {with("modules", {{{"name", "GoToOffice"}, {"action", "no spaces"}}}), 400, "world.modules[0].action"},
      {with("modules", {{{"name", "GoToOffice"}, {"goal", "x"}}}), 400, "world.modules[0].goal"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "teleport"}}}), 400, "world.modules[0].kind"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "service"}}}), 400, "world.modules[0].service"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "service"}, {"service", "/go"}, {"action", "/go"}}}), 400,
       "world.modules[0].action"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "service"}, {"service", "/go"}, {"request", 1}}}), 400,
       "world.modules[0].request"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "actionlib"}, {"action", "/move_base"}}}), 400,
       "world.modules[0].action_type"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "topic"}, {"topic", "/go"}, {"type", "std_msgs/Empty"},
                         {"message", json::object()}}}), 400, "world.modules[0].until"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "topic"}, {"topic", "/go"}, {"type", "std_msgs/Empty"},
                         {"message", json::object()}, {"until", "AtOffice"}, {"stop", "halt"}}}), 400, "world.modules[0].stop"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "topic"}, {"topic", "/go"}, {"type", "std_msgs/Empty"},
                         {"message", json::object()}, {"until", "AtOffice"}, {"timeout", -1}}}), 400, "world.modules[0].timeout"},
      {with("modules", {{{"name", "GoToOffice"}, {"kind", "topic"}, {"topic", "/go"}, {"type", "std_msgs/Empty"},
                         {"message", json::object()}, {"until", "!AtHome"}}}), 422, "world.modules[0].until"},
      {with("cmd_vel", "cmd vel"), 400, "world.cmd_vel"},
      {with("conditions", {{{"name", "AtOffice"}, {"predicate", {{"above", "x"}}}}}), 400, "world.conditions[0].predicate.above"},
      {with("conditions", {{{"name", "AtOffice"}, {"predicate", {{"above", 1}, {"below", 2}}}}}), 400, "world.conditions[0].predicate"},
      {with("conditions", {{{"name", "AtOffice"}, {"max_age", 0}}}), 400, "world.conditions[0].max_age"},
      {with("conditions", {{{"name", "AtOffice"}}, {{"name", "AtOffice"}}}), 400, "world.conditions[1].name"},
      {with("tick", -1), 400, "world.tick"},
      {[&] { json w = with("tick", 0.001); w["horizon"] = 10000; return w; }(), 400, "world.horizon"},
      {with("sensors", {{{"name", "AtOffice"}, {"topic", "/x"}, {"type", "std_msgs/Float64"}}}), 422, "world.sensors[0].name"},
      {with("rewards", {{{"goal", "deliver_mail"}, {"kind", "forever"}}}), 400, "world.rewards[0].kind"},
      {with("conditions", {{{"name", "AtHome"}}}), 422, "world.conditions[0].name"},
      {with("modules", {{{"name", "Fly"}}}), 422, "world.modules[0].name"},
      {with("rewards", {{{"goal", "win"}}}), 422, "world.rewards[0].goal"},
      {no_domain, 422, "world.conditions"},
  };
  for (const auto& c : cases) {
    const auto r = d.post("/v1/agents", {{"network", "office"}, {"learner", "san-rl"}, {"world", c.world}});
    EXPECT_EQ(r.status, c.status) << c.world.dump() << " -> " << r.body;
    const auto body = json::parse(r.body, nullptr, false);
    EXPECT_EQ(body["error"]["path"], c.path) << c.world.dump() << " -> " << r.body;
  }
  const auto unbound = d.post("/v1/agents", {{"network", "office"}, {"learner", "san-rl"}, {"world", no_domain}});
  EXPECT_NE(unbound.json()["error"]["message"].get<std::string>().find("\"AtMailroom\" is not bound"), std::string::npos)
      << unbound.body;
  EXPECT_EQ(d.get("/v1/agents").json()["items"].size(), 0U) << "nothing stored";

  // Bindings written out whole: a Nav2 robot's skill beside the simbot's naming.
  json nav2 = office;
  const json nav2_goal = json::parse(R"({"pose": {"header": {"frame_id": "map"}, "pose": {"position": {"x": 2.0, "y": 1.0}}}})");
  nav2["modules"] = json::array({{{"name", "GoToOffice"},
                                  {"action", "/navigate_to_pose"},
                                  {"action_type", "nav2_msgs/action/NavigateToPose"},
                                  {"goal", nav2_goal}}});
  nav2["conditions"] = {{{"name", "AtOffice"}, {"topic", "/office_distance"}, {"type", "std_msgs/msg/Float64"},
                         {"predicate", {{"below", 0.5}}}, {"max_age", 2}}};
  const auto r = d.post("/v1/agents", {{"network", "office"}, {"learner", "san-rl"}, {"world", nav2}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto world = r.json()["world"];
  EXPECT_EQ(world["modules"][1]["action"], "/navigate_to_pose") << "in the network's order: " << world.dump();
  EXPECT_EQ(world["modules"][1]["goal"]["pose"]["pose"]["position"]["x"], 2.0);
  EXPECT_EQ(world["modules"][0]["action"], "/sanrl/modules/GoToMailroom");
  EXPECT_EQ(world["conditions"][1]["predicate"], json({{"below", 0.5}}));
  EXPECT_EQ(world["conditions"][0]["topic"], "/sanrl/conditions/AtMailroom");
  // The README's ROS 1 robot: move_base through actionlib, a docking service, a fan on a topic.
  ASSERT_EQ(d.post("/v1/networks", json::parse(R"({"name": "dock", "conditions": ["AtDock", "Docked", "Cool"],
      "modules": [{"name": "GoToDock", "pre": ["!AtDock"], "add": ["AtDock"]},
                  {"name": "Dock", "pre": ["AtDock", "!Docked"], "add": ["Docked"]},
                  {"name": "CoolDown", "pre": ["!Cool"], "add": ["Cool"]}],
      "goals": [{"name": "docked", "literal": "Docked"}, {"name": "cool", "literal": "Cool"}]})")).status, 201);
  const json ros1 = json::parse(R"({"kind": "robot", "url": "ws://robot:9090", "clock": "", "reset_service": "", "cmd_vel": "/cmd_vel",
   "tick": 0.2, "horizon": 600,
   "conditions": [{"name": "AtDock", "topic": "/dock_distance", "type": "std_msgs/Float64", "predicate": {"below": 0.1}},
                  {"name": "Docked", "topic": "/docked", "type": "std_msgs/Bool"},
                  {"name": "Cool", "topic": "/temperature", "type": "sensor_msgs/Temperature",
                   "field": "temperature", "predicate": {"below": 40}, "max_age": 5}],
   "modules": [{"name": "GoToDock", "kind": "actionlib", "action": "/move_base", "action_type": "move_base_msgs/MoveBaseAction",
                "goal": {"target_pose": {"header": {"frame_id": "map"}, "pose": {"position": {"x": 0.5, "y": 0.0},
                                                                                  "orientation": {"w": 1.0}}}}},
               {"name": "Dock", "kind": "service", "service": "/dock", "request": {}},
               {"name": "CoolDown", "kind": "topic", "topic": "/fan", "type": "std_msgs/Bool", "message": {"data": true},
                "until": "Cool", "timeout": 120, "stop": {"data": false}}]})");
  const auto docking = d.post("/v1/agents", {{"network", "dock"}, {"learner", "san-rl"}, {"world", ros1}});
  ASSERT_EQ(docking.status, 201) << docking.body;
  EXPECT_EQ(docking.json()["world"]["modules"][2]["stop"], json({{"data", false}}));
  EXPECT_EQ(docking.json()["world"]["cmd_vel"], "/cmd_vel");
  json clash = ros1;
  clash["modules"][2]["type"] = "std_msgs/Float64";
  clash["modules"][2]["topic"] = "/docked";
  EXPECT_EQ(d.post("/v1/agents", {{"network", "dock"}, {"learner", "san-rl"}, {"world", clash}}).status, 400)
      << "a topic read as a Bool and published as a Float64";

  // The stored document reads back the same after a restart.
  const auto id = r.json()["id"].get<std::int64_t>();
  d.signal(SIGTERM);
  ASSERT_EQ(d.wait(10s), 0);
  Daemon again(dir.path() + "/sanrl.db");
  EXPECT_EQ(again.get("/v1/agents/" + std::to_string(id)).json()["world"], world);
}

// Issue 18 on a robot: navigation-continuous runs on the robot's navigation task, whose sensors
// are the simulator's, read from what the robot reports. Every tick frame carries the readings,
// each what the frame's own pose, health and detections give.
TEST(Bridge, AContinuousNetworkReadsTheRobotsSensors) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  Simbot bot(dir.path() + "/simbot.log");
  const auto created = d.post("/v1/agents", {{"network", "navigation-continuous"}, {"learner", "san-rl"},
                                             {"world", {{"kind", "robot"}, {"url", bot.url()}}}, {"seed", 7}});
  ASSERT_EQ(created.status, 201) << created.body;
  const auto id = created.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  StreamClient stream(d.port(), base + "/stream?tick_hz=20&decision_hz=all&episode_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto distance = [](double x0, double y0, double x1, double y1) { return std::hypot(x1 - x0, y1 - y0); };
  std::size_t ticks = 0, seen = 0, unseen = 0;
  json episode;
  ASSERT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "episode") episode = f;
        if (f["type"] != "tick") return !episode.is_null();
        ++ticks;
        const auto& r = f["readings"];
        EXPECT_EQ(r.size(), 5U) << f.dump();
        EXPECT_EQ(r["health"], f["health"]) << f.dump();
        EXPECT_NEAR(r["time_left"].get<double>(), 60 - f["time"].get<double>(), 1e-9) << f.dump();
        const double x = f["pose"]["x"], y = f["pose"]["y"];
        EXPECT_NEAR(r["target_distance"].get<double>(), distance(x, y, 20, 0), 1e-9) << "the paper map's target";
        double nearest = 1e6;
        for (const auto& e : f["enemies"]) nearest = std::min(nearest, distance(x, y, e["x"], e["y"]));
        EXPECT_NEAR(r["enemy_distance"].get<double>(), nearest, 1e-9) << f.dump();
        EXPECT_EQ(r["in_fire_range"].get<double>(), nearest <= 6.0 ? 1.0 : 0.0) << "the paper enemy's 6 m";
        (f["enemies"].empty() ? unseen : seen) += 1;
        return false;
      },
      120s));
  EXPECT_GT(ticks, 20U);
  EXPECT_GT(seen, 0U) << "the enemy on the way is detected";
  EXPECT_GT(unseen, 0U) << "and out of sight at the start (1e6)";
  EXPECT_EQ(wait_run(d, id, run.json()["id"])["status"], "completed");
}

// The simbot dies mid-episode: the robot link reports it, the episode pauses, and when the
// simbot is back the link reconnects and the run completes.
TEST(Bridge, ARobotThatDiesMidEpisodeIsReportedAndReconnected) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  auto bot = std::make_unique<Simbot>(dir.path() + "/simbot.log");
  const auto port = bot->port();
  const auto id = create_agent(d, {{"kind", "robot"}, {"url", bot->url()}, {"reconnect_max", 0.5}});
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202) << run.body;
  // Into the episode.
  ASSERT_TRUE(stream.until([](const json& f) { return f["type"] == "tick" && f["time"].get<double>() > 1.0; }, 60s));
  bot->kill();
  // Reported on the stream and on the agent.
  json down;
  bool paused = false;
  EXPECT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "link" && f["state"] != "connected") down = f;
        if (f["type"] == "tick" && f.value("paused", false)) paused = true;
        return !down.is_null() && paused;
      },
      60s))
      << "a link frame says the robot is gone (" << !down.is_null() << "), the episode pauses without odometry ("
      << paused << ")";
  EXPECT_FALSE(down.value("error", std::string()).empty()) << down.dump();
  EXPECT_NE(link_state(d, id), "connected");
  EXPECT_EQ(d.get(base + "/runs/" + std::to_string(run.json()["id"].get<int>())).json()["status"], "running");
  // Back.
  bot = std::make_unique<Simbot>(dir.path() + "/simbot2.log", std::vector<std::string>{}, port);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  EXPECT_EQ(d.get(base).json()["link"]["connects"], 2);
  const auto finished = wait_run(d, id, run.json()["id"]);
  EXPECT_EQ(finished["status"], "completed") << finished.dump() << d.log();
  EXPECT_EQ(d.get(base + "/episodes").json()["total"], 1);
  EXPECT_GE(metric(d, "sanrl_bridge_connects_total{agent=\"" + std::to_string(id) + "\"}"), 2);
}

// ---- faults, with a robot the test plays ----

// Odometry stops: a zero Twist within the limit, no motion while it is stale, motion again
// when it is back, and a zero Twist when the run is cancelled.
TEST(Bridge, StaleOdometryStopsTheRobotWithinTheLimit) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  FakeRobot robot;
  const double limit = 0.3;
  const auto id = create_agent(d, {{"kind", "robot"}, {"url", robot.url()}, {"odom_timeout", limit}});
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  StreamClient stream(d.port(), base + "/stream?decision_hz=all&episode_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto started = Clock::now();
  ASSERT_TRUE(eventually([&] { return robot.moving_since(started); }, 10s)) << "the robot is driven";
  EXPECT_EQ(robot.resets(), 1) << "each episode starts with the reset service";

  robot.publishing(false);
  const auto stopped = Clock::now();
  ASSERT_TRUE(eventually(
      [&] {
        auto c = robot.commands();
        return c.back().at > stopped && c.back().linear == 0 && c.back().angular == 0;
      },
      5s));
  const auto zero_at = robot.commands().back().at;
  const double after = std::chrono::duration<double>(zero_at - stopped).count();
  EXPECT_LT(after, limit + 0.5) << "zero Twist " << after << " s after the last odometry";
  EXPECT_TRUE(stream.until([](const json& f) { return f["type"] == "tick" && f.value("paused", false); }, 30s))
      << "tick frames say the episode is paused";
  // Not a wait for something to happen but a window in which nothing may: no command moves
  // the robot while its odometry is stale.
  std::this_thread::sleep_for(500ms);
  EXPECT_FALSE(robot.moving_since(zero_at)) << "no motion on stale odometry";

  const auto resumed = Clock::now();
  robot.publishing(true);
  EXPECT_TRUE(eventually([&] { return robot.moving_since(resumed); }, 5s)) << "driven again";

  const auto cancelling = Clock::now();
  ASSERT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<int>())).status, 202);
  EXPECT_EQ(wait_run(d, id, run.json()["id"])["status"], "cancelled");
  EXPECT_TRUE(eventually(
      [&] {
        const auto last = robot.commands().back();
        return last.at > cancelling && last.linear == 0 && last.angular == 0;
      },
      5s))
      << "the last command is a zero Twist";
  EXPECT_EQ(d.get(base + "/episodes").json()["total"], 0) << "the cancelled episode is not stored";
}

// Issue 18: a robot's own topics as sensors, each a field of a message, a number or a Bool. A
// continuous condition reads one through its activator (a Bool through the boolean activator:
// a boolean condition by the same binding); the ticks carry the readings; a sensor whose
// messages stop pauses the episode with the robot stopped, as stale odometry does. Bad
// declarations are refused naming the field.
TEST(Bridge, DeclaredSensorsReadTopicFieldsAndAStaleOnePausesTheEpisode) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  FakeRobot robot;
  json network = d.get("/v1/networks/navigation").json()["network"];
  network["name"] = "charged";
  network["conditions"].push_back({{"name", "BatteryLow"}, {"sensor", "battery"},
                                   {"activator", {{"kind", "ramp"}, {"from", 0.2}, {"to", 0.4}, {"inverse", true}}}});
  network["conditions"].push_back({{"name", "Docked"}, {"sensor", "docked"}, {"activator", {{"kind", "boolean"}}}});
  ASSERT_EQ(d.post("/v1/networks", network).status, 201);
  const json sensors = json::parse(R"([
    {"name": "battery", "topic": "/battery", "type": "sensor_msgs/BatteryState", "field": "percentage", "max_age": 0.4},
    {"name": "docked", "topic": "/docked", "type": "std_msgs/Bool"}])");
  const json world = {{"kind", "robot"}, {"url", robot.url()}, {"sensors", sensors}};
  const std::vector<std::tuple<std::string, json, int, std::string>> bad = {
      {"field", "cell_voltage..0", 400, "world.sensors[0].field"},
      {"name", "health", 400, "world.sensors[0].name"},
      {"topic", "not a topic", 400, "world.sensors[0].topic"},
      {"max_age", 0, 400, "world.sensors[0].max_age"},
      {"type", "std_msgs/Float32", 400, "world.sensors[1].type"},  // /battery read twice, as two types
  };
  for (const auto& [key, value, status, path] : bad) {
    auto w = world;
    w["sensors"][0][key] = value;
    if (key == "type") w["sensors"][1]["topic"] = "/battery";
    const auto r = d.post("/v1/agents", {{"network", "charged"}, {"learner", "san-rl"}, {"world", w}});
    EXPECT_EQ(r.status, status) << key << ": " << r.body;
    EXPECT_EQ(r.json()["error"]["path"], path) << r.body;
  }
  auto missing = world;
  missing["sensors"].erase(1);
  const auto unbound = d.post("/v1/agents", {{"network", "charged"}, {"learner", "san-rl"}, {"world", missing}});
  EXPECT_EQ(unbound.status, 422) << unbound.body;
  EXPECT_NE(unbound.json()["error"]["message"].get<std::string>().find(
                R"(no sensor "docked" (it provides enemy_distance, in_fire_range, health, target_distance, time_left, battery))"),
            std::string::npos)
      << unbound.body;
  EXPECT_TRUE(d.get("/v1/agents").json()["items"].empty()) << "nothing made of a bad request";

  const auto created = d.post("/v1/agents", {{"network", "charged"}, {"learner", "san-rl"}, {"world", world}});
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.json()["world"]["sensors"][1]["field"], "data") << "defaults shown";
  EXPECT_EQ(created.json()["world"]["sensors"][1]["max_age"], 1.0);
  const auto id = created.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  StreamClient stream(d.port(), base + "/stream?tick_hz=20&episode_hz=0");
  auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202) << run.body;
  ASSERT_TRUE(stream.until(
      [](const json& f) {
        return f["type"] == "tick" && f["readings"].value("battery", -1.0) == 0.35 && f["readings"].value("docked", -1.0) == 1.0;
      },
      30s))
      << "the percentage of the BatteryState, and a Bool as 1";
  const auto started = Clock::now();
  ASSERT_TRUE(eventually([&] { return robot.moving_since(started); }, 10s)) << "the robot is driven";

  robot.battery(false);
  const auto stopped = Clock::now();
  EXPECT_TRUE(stream.until([](const json& f) { return f["type"] == "tick" && f.value("paused", false); }, 30s))
      << "a stale sensor pauses the episode";
  ASSERT_TRUE(eventually(
      [&] {
        auto c = robot.commands();
        return c.back().at > stopped && c.back().linear == 0 && c.back().angular == 0;
      },
      5s))
      << "with the robot stopped";
  const auto zero_at = robot.commands().back().at;
  EXPECT_LT(std::chrono::duration<double>(zero_at - stopped).count(), 0.4 + 0.5) << "within max_age and a period";
  std::this_thread::sleep_for(500ms);
  EXPECT_FALSE(robot.moving_since(zero_at)) << "no motion while the battery's reading is stale";
  const auto resumed = Clock::now();
  robot.battery(true);
  EXPECT_TRUE(eventually([&] { return robot.moving_since(resumed); }, 5s)) << "driven again";
  ASSERT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<int>())).status, 202);
  EXPECT_EQ(wait_run(d, id, run.json()["id"])["status"], "cancelled");
}

// Frames the bridge cannot use are counted in /metrics and never move the robot.
TEST(Bridge, MalformedAndUnknownFramesAreCountedAndNeverCommandTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  FakeRobot robot;
  robot.publishing(false);
  const auto id = create_agent(d, {{"kind", "robot"}, {"url", robot.url()}});
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  const auto pose = [](const char* x) {
    return std::string(R"({"op":"publish","topic":"/odom","msg":{"pose":{"pose":{"position":{"x":)") + x +
           R"(,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}}}})";
  };
  const char* malformed[] = {"not json", "[1,2,3]", R"({"op":42})", R"({"no":"op"})", "{\"op\":\"publish\""};
  const char* unknown[] = {R"({"op":"teleport","x":10})", R"({"op":"bogus"})"};
  const std::string bad[] = {
      R"({"op":"publish","topic":"/odom","msg":{"pose":{}}})",
      pose("\"far\""),
      R"({"op":"publish","topic":"/odom","msg":{"header":{"stamp":{"secs":1,"nanosec":2}},"pose":{"pose":{"position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}}}})",
      R"({"op":"publish","topic":"/odom","msg":{"pose":{"pose":{"position":{"x":0,"y":0},"orientation":{"x":0,"y":0,"z":0,"w":0}}}}})",
      R"({"op":"publish","topic":"/sanrl/health","msg":{"data":"low"}})",
      R"({"op":"publish","topic":"/sanrl/enemies","msg":{"poses":[{"position":{"x":1}}]}})",
      R"({"op":"publish","topic":"/odom"})",
      R"({"op":"publish","topic":"/odom","msg":{"header":{"stamp":{"sec":"now","nanosec":0}}}})",
      // A response nobody waits for (a reset answered after its timeout): it once deadlocked the link.
      R"({"op":"service_response","service":"/sanrl/reset","id":"sanrl_call_999","result":true,"values":{}})",
  };
  for (int round = 0; round < 3; ++round) {
    for (const char* m : malformed) robot.send_raw(m);
    for (const char* m : unknown) robot.send_raw(m);
    for (const auto& m : bad) robot.send_raw(m);
  }
  const std::string agent = "agent=\"" + std::to_string(id) + "\"";
  const auto refused = [&](const char* kind) {
    return metric(d, "sanrl_bridge_frames_refused_total{" + agent + ",kind=\"" + kind + "\"}");
  };
  ASSERT_TRUE(eventually([&] { return refused("bad_message") >= 27; }, 10s)) << d.get("/metrics").body;
  EXPECT_EQ(refused("malformed_frame"), 15);
  EXPECT_EQ(refused("unknown_op"), 6);
  EXPECT_EQ(refused("bad_message"), 27);
  for (const auto& c : robot.commands()) {
    EXPECT_EQ(c.linear, 0) << "only the zero Twist sent on connecting";
    EXPECT_EQ(c.angular, 0);
  }
  EXPECT_EQ(link_state(d, id), "connected") << "bad frames do not break the link";
  EXPECT_EQ(d.get("/v1/health").json()["status"], "ok");
  EXPECT_NE(d.log().find("refused a frame"), std::string::npos) << "logged";
  // A well-formed pose after all that is taken: a run starts and drives.
  robot.publishing(true);
  const auto started = Clock::now();
  auto run = d.post("/v1/agents/" + std::to_string(id) + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202);
  EXPECT_TRUE(eventually([&] { return robot.moving_since(started); }, 10s));
  ASSERT_EQ(d.request("DELETE", "/v1/agents/" + std::to_string(id) + "/runs/" + std::to_string(run.json()["id"].get<int>())).status,
            202);
  wait_run(d, id, run.json()["id"]);
}

// SIGTERM while the robot is driven: the last command it gets is a zero Twist.
TEST(Bridge, DaemonShutdownStopsTheRobot) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  FakeRobot robot;
  const auto id = create_agent(d, {{"kind", "robot"}, {"url", robot.url()}});
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s)) << d.log();
  const auto started = Clock::now();
  ASSERT_EQ(d.post("/v1/agents/" + std::to_string(id) + "/runs", {{"mode", "test"}, {"episodes", 1}}).status, 202);
  ASSERT_TRUE(eventually([&] { return robot.moving_since(started); }, 10s));
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(10s), 0) << d.log();
  const auto last = robot.commands().back();
  EXPECT_EQ(last.linear, 0);
  EXPECT_EQ(last.angular, 0);
}

// Among replicas (docs/cluster.md) a robot's link belongs to the replica running its run: it
// moves with the run's lease. Killed, the first replica sends nothing more (the robot's own
// command timeout stops it); the one resuming the run opens the link, and its first command
// is a zero Twist; a cancel there ends with one too, and closes the link.
TEST(Bridge, AmongReplicasTheRobotLinkMovesWithTheRun) {
  sanrl::test::TempPostgresDatabase pg;
  auto a = std::make_unique<Daemon>(pg.uri(), std::vector<std::string>{"--replica", "a", "--lease", "1"});
  Daemon b(pg.uri(), {"--replica", "b", "--lease", "1"});
  FakeRobot robot;
  const auto id = create_agent(*a, {{"kind", "robot"}, {"url", robot.url()}});
  const auto path = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return b.get(path).status == 200; }, 5s));
  EXPECT_EQ(link_state(*a, id), "none") << "no run, no link";
  const auto started = Clock::now();
  const auto run = a->post(path + "/runs", {{"mode", "test"}, {"episodes", 50}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return robot.moving_since(started); }, 10s)) << a->log();
  EXPECT_EQ(link_state(*a, id), "connected");
  EXPECT_EQ(link_state(b, id), "none") << "only the replica running it holds the link";

  a->signal(SIGKILL);
  ASSERT_EQ(a->wait(5s), 128 + SIGKILL);
  const auto killed = Clock::now();
  ASSERT_TRUE(eventually([&] { return link_state(b, id) == "connected"; }, 15s)) << b.log();
  ASSERT_TRUE(eventually([&] { return robot.moving_since(killed); }, 15s)) << "b drives the robot now: " << b.log();
  std::optional<FakeRobot::Command> first;
  for (const auto& c : robot.commands())
    if (c.at >= killed) {
      first = c;
      break;
    }
  ASSERT_TRUE(first);
  EXPECT_EQ(first->linear, 0) << "b's first command stops the robot";
  EXPECT_EQ(first->angular, 0);

  const auto cancel = b.request("DELETE", path + "/runs/" + std::to_string(run_id));
  EXPECT_EQ(cancel.status, 202);
  EXPECT_EQ(b.wait_run(id, run_id, 20s)["status"], "cancelled");
  EXPECT_TRUE(eventually([&] { return link_state(b, id) == "none"; }, 10s)) << "closed with the run";
  const auto last = robot.commands().back();
  EXPECT_EQ(last.linear, 0);
  EXPECT_EQ(last.angular, 0);
}

// A robot whose skills are actions, among replicas: the replica handing its run over (SIGTERM)
// cancels the running goal at the robot as its link closes, and the replica taking the run
// over with the lease sends the next goal over its own link.
TEST(Bridge, AmongReplicasTheRunningGoalIsCancelledWhenTheLinkMoves) {
  sanrl::test::TempPostgresDatabase pg;
  auto a = std::make_unique<Daemon>(pg.uri(), std::vector<std::string>{"--replica", "a", "--lease", "1"});
  Daemon b(pg.uri(), {"--replica", "b", "--lease", "1"});
  ActionRobot robot;
  ASSERT_EQ(a->post("/v1/networks", ActionRobot::network()).status, 201);
  const auto r = a->post("/v1/agents", {{"network", "chores"}, {"learner", "san-rl"}, {"world", robot.world()}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto id = r.json()["id"].get<std::int64_t>();
  const auto path = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return b.get(path).status == 200; }, 5s));
  const auto started = Clock::now();
  const auto run = a->post(path + "/runs", {{"mode", "test"}, {"episodes", 50}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return robot.goal_since(started); }, 10s)) << a->log();
  EXPECT_EQ(link_state(b, id), "none") << "only the replica running it holds the link";

  const auto handed = Clock::now();
  a->signal(SIGTERM);
  std::optional<Clock::time_point> cancelled;
  EXPECT_TRUE(eventually([&] { return (cancelled = robot.cancelled_after(handed)).has_value(); }, 5s)) << a->log();
  if (cancelled)
    std::cout << "the link moving: cancel at the robot "
              << std::chrono::duration<double, std::milli>(*cancelled - handed).count() << " ms after SIGTERM\n";
  ASSERT_TRUE(cancelled.has_value());
  EXPECT_EQ(a->wait(10s), 0) << a->log();
  ASSERT_TRUE(eventually([&] { return link_state(b, id) == "connected"; }, 15s)) << b.log();
  EXPECT_TRUE(eventually([&] { return robot.goal_since(handed + 1ms) && robot.goals().back().at > *cancelled; }, 15s))
      << "b runs the next goal: " << b.log();
  EXPECT_EQ(b.request("DELETE", path + "/runs/" + std::to_string(run_id)).status, 202);
  EXPECT_EQ(b.wait_run(id, run_id, 20s)["status"], "cancelled");
  EXPECT_TRUE(eventually([&] { return robot.cancels().size() == robot.goals().size(); }, 5s))
      << robot.cancels().size() << " cancels for " << robot.goals().size() << " goals: none left running";
}

// Deleting the agent, or giving it another world, closes its robot link.
TEST(Bridge, ChangingOrDeletingTheWorldClosesTheLink) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  FakeRobot robot;
  const auto id = create_agent(d, {{"kind", "robot"}, {"url", robot.url()}});
  const auto base = "/v1/agents/" + std::to_string(id);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s));
  ASSERT_EQ(d.put(base + "/world", {{"kind", "sim"}, {"map", "paper"}}).status, 200);
  EXPECT_EQ(link_state(d, id), "none");
  ASSERT_EQ(d.put(base + "/world", {{"kind", "robot"}, {"url", robot.url()}}).status, 200);
  ASSERT_TRUE(eventually([&] { return link_state(d, id) == "connected"; }, 10s));
  ASSERT_EQ(d.request("DELETE", base).status, 204);
  EXPECT_EQ(d.get(base).status, 404);
  // A daemon restarted on the same database reconnects its robot agents.
  const auto id2 = create_agent(d, {{"kind", "robot"}, {"url", robot.url()}});
  d.signal(SIGTERM);
  ASSERT_EQ(d.wait(10s), 0) << d.log();
  Daemon again(dir.path() + "/sanrl.db");
  EXPECT_TRUE(eventually([&] { return link_state(again, id2) == "connected"; }, 10s)) << again.log();
}

}  // namespace
}  // namespace sanrl::test
