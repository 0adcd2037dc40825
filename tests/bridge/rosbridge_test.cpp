// The rosbridge v2 protocol as a robot speaks it: the messages the bridge reads (ROS 1 and
// ROS 2 shapes), the robot settings users write, and the subscription options a rosbridge
// server honours (sanrl-simbot's server, driven here by a plain Beast client).
#include <chrono>
#include <future>
#include <mutex>
#include <cmath>
#include <numbers>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <gtest/gtest.h>

#include "robot_bridge/robot_link.hpp"
#include "robot_bridge/robot_world.hpp"
#include "robot_bridge/rosbridge.hpp"
#include "robot_bridge/rosbridge_server.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {

using namespace std::chrono_literals;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

json odom(double x, double y, double yaw, const json& stamp) {
  return {{"header", {{"stamp", stamp}, {"frame_id", "odom"}}},
          {"pose",
           {{"pose",
             {{"position", {{"x", x}, {"y", y}, {"z", 0}}},
              {"orientation", {{"x", 0}, {"y", 0}, {"z", std::sin(yaw / 2)}, {"w", std::cos(yaw / 2)}}}}}}}};
}

TEST(Rosbridge, ReadsOdometryWithRos1AndRos2Stamps) {
  auto ros1 = parse_odometry(odom(1.5, -2, std::numbers::pi / 2, {{"secs", 10}, {"nsecs", 500}}));
  ASSERT_TRUE(ros1) << ros1.error().what();
  EXPECT_DOUBLE_EQ(ros1.value().pose.position.x, 1.5);
  EXPECT_DOUBLE_EQ(ros1.value().pose.position.y, -2);
  EXPECT_NEAR(ros1.value().pose.heading, std::numbers::pi / 2, 1e-12);
  EXPECT_EQ(ros1.value().stamp, (Stamp{10, 500}));
  auto ros2 = parse_odometry(odom(0, 0, -3.0, {{"sec", 1797206400}, {"nanosec", 999999999}}));
  ASSERT_TRUE(ros2) << ros2.error().what();
  EXPECT_NEAR(ros2.value().pose.heading, -3.0, 1e-12);
  EXPECT_EQ(ros2.value().stamp, (Stamp{1797206400, 999999999}));
  // A quaternion that is not of unit length gives the same yaw.
  json scaled = odom(0, 0, 0, {{"sec", 1}, {"nanosec", 0}});
  scaled["pose"]["pose"]["orientation"] = {{"x", 0}, {"y", 0}, {"z", 2 * std::sin(0.4)}, {"w", 2 * std::cos(0.4)}};
  EXPECT_NEAR(parse_odometry(scaled).value().pose.heading, 0.8, 1e-12);
  // What we publish reads back.
  const auto ours = odometry_message({{3, 4}, 1.0}, {}, {5, 6}, StampStyle::ros1, 1);
  EXPECT_NEAR(parse_odometry(ours).value().pose.heading, 1.0, 1e-12);
  EXPECT_EQ(parse_odometry(ours).value().stamp, (Stamp{5, 6}));
}

TEST(Rosbridge, MessagesOfTheWrongShapeNameTheField) {
  struct Case {
    json msg;
    const char* path;
  };
  json no_w = odom(0, 0, 0, {{"sec", 1}, {"nanosec", 0}});
  no_w["pose"]["pose"]["orientation"].erase("w");
  json string_x = odom(0, 0, 0, {{"sec", 1}, {"nanosec", 0}});
  string_x["pose"]["pose"]["position"]["x"] = "1";
  const Case cases[] = {
      {json::array(), "(message)"},
      {{{"pose", 1}}, "pose"},
      {{{"pose", {{"pose", {{"position", {{"x", 0}, {"y", 0}}}}}}}}, "pose.pose.orientation"},
      {no_w, "pose.pose.orientation.w"},
      {string_x, "pose.pose.position.x"},
      {odom(0, 0, 0, {{"secs", 1}, {"nanosec", 0}}), "header.stamp.nsecs"},
      {odom(0, 0, 0, {{"sec", 1}, {"nanosec", 2000000000}}), "header.stamp.nanosec"},
      {odom(0, 0, 0, {{"sec", 1}, {"secs", 1}}), "header.stamp"},
  };
  for (const auto& c : cases) {
    auto r = parse_odometry(c.msg);
    ASSERT_FALSE(r) << c.msg.dump();
    EXPECT_EQ(r.error().path, c.path) << r.error().what();
  }
  EXPECT_EQ(parse_pose_array({{"poses", {{{"position", {{"x", 1}}}}}}}).error().path, "poses[0].position.y");
  EXPECT_EQ(parse_float32({{"data", "x"}}).error().path, "data");
  // A sensor's field: a number, a boolean as 1 or 0, through objects and arrays.
  const json battery = {{"percentage", 0.5}, {"present", true}, {"cell_voltage", {3.7, 3.6}},
                        {"header", {{"frame_id", "base"}}}};
  EXPECT_EQ(parse_field_reading(battery, "percentage").value(), 0.5);
  EXPECT_EQ(parse_field_reading(battery, "present").value(), 1.0);
  EXPECT_EQ(parse_field_reading({{"data", false}}, "data").value(), 0.0);
  EXPECT_EQ(parse_field_reading(battery, "cell_voltage.1").value(), 3.6);
  EXPECT_EQ(parse_field_reading(battery, "cell_voltage.2").error().path, "cell_voltage.2");
  EXPECT_EQ(parse_field_reading(battery, "header.frame_id").error().message, "expected a number or a boolean");
  EXPECT_EQ(parse_field_reading(battery, "header.stamp.sec").error().path, "header.stamp");
  EXPECT_EQ(parse_field_reading(battery, "voltage").error().message, "no such field");
  EXPECT_TRUE(valid_field_path("pose.pose.position.x"));
  for (const char* bad : {"", ".x", "x.", "a..b", "a b", "a/b"}) EXPECT_FALSE(valid_field_path(bad)) << bad;
  EXPECT_EQ(parse_twist({{"linear", {{"x", 1}}}}).error().path, "angular");
  EXPECT_FALSE(parse_frame("{\"op\":1}"));
  EXPECT_FALSE(parse_frame("[]"));
  EXPECT_FALSE(parse_frame("{"));
  EXPECT_EQ(parse_frame(R"({"op":"publish","topic":"/a","msg":{}})").value().op, "publish");
}

TEST(Rosbridge, RobotSettingsAreCheckedNamingTheField) {
  const auto ok = parse_robot_world({{"kind", "robot"}, {"url", "ws://10.0.0.2:9090/ros"}}, "world");
  ASSERT_TRUE(ok) << ok.error().what();
  EXPECT_EQ(ok.value().link.odom.topic, "/odom");
  EXPECT_EQ(ok.value().odom_timeout, 0.5);
  EXPECT_EQ(to_json(ok.value())["topics"]["cmd_vel"]["type"], "geometry_msgs/Twist");
  EXPECT_FALSE(to_json(ok.value()).contains("sensors")) << "a world without them reads as it always has";
  const auto sensed = parse_robot_world({{"kind", "robot"}, {"url", "ws://10.0.0.2:9090"},
                                         {"sensors", {{{"name", "level"}, {"topic", "/odom"}, {"type", "nav_msgs/Odometry"},
                                                       {"field", "pose.pose.position.z"}}}}},
                                        "world");
  ASSERT_TRUE(sensed) << sensed.error().what();
  EXPECT_EQ(to_json(sensed.value())["sensors"],
            json::parse(R"([{"name": "level", "topic": "/odom", "type": "nav_msgs/Odometry",
                             "field": "pose.pose.position.z", "max_age": 1.0}])"))
      << "a field of a topic the task reads already";
  EXPECT_EQ(parse_robot_world(to_json(sensed.value()), "world").value().link.sensors.size(), 1U);
  EXPECT_TRUE(parse_robot_world({{"kind", "robot"}, {"url", "ws://10.0.0.2:9090"},
                                 {"sensors", {{{"name", "hp"}, {"topic", "/sanrl/health"}, {"type", "std_msgs/msg/Float32"}}}}},
                                "world"))
      << "a type in its ROS 2 spelling is the same type";
  EXPECT_EQ(parse_ws_url("ws://10.0.0.2:9090/ros").value().target, "/ros");
  EXPECT_EQ(parse_ws_url("ws://robot.local").value().port, "80");
  struct Case {
    json doc;
    const char* path;
  };
  const auto with = [](const char* key, json value) {
    json d = {{"kind", "robot"}, {"url", "ws://127.0.0.1:9090"}};
    d[key] = std::move(value);
    return d;
  };
  const Case cases[] = {
      {{{"kind", "robot"}}, "world.url"},
      {with("url", "wss://127.0.0.1:9090"), "world.url"},
      {with("url", "ws://:9090"), "world.url"},
      {with("url", "ws://127.0.0.1:0"), "world.url"},
      {with("url", "ws://127.0.0.1:99999"), "world.url"},
      {with("url", "ws://127.0.0.1:65536"), "world.url"},
      {with("url", 9090), "world.url"},
      {with("control_rate", 0), "world.control_rate"},
      {with("control_rate", 1e9), "world.control_rate"},
      {with("throttle_rate", 1.5), "world.throttle_rate"},
      {with("queue_length", -1), "world.queue_length"},
      {with("odom_timeout", "fast"), "world.odom_timeout"},
      {with("reset_service", "no spaces"), "world.reset_service"},
      {with("reset_seed", 1), "world.reset_seed"},
      {with("topics", {{"odom", {{"topic", "/o"}, {"kind", "x"}}}}), "world.topics.odom.kind"},
      {with("topics", {{"odom", {{"type", "Odometry"}}}}), "world.topics.odom.type"},
      {with("topics", {{"lidar", {}}}), "world.topics.lidar"},
      {with("topics", {{"odom", {{"topic", "/cmd_vel"}}}}), "world.topics"},
      {with("reconnect_min", 10), "world.reconnect_max"},
      {with("colour", "red"), "world.colour"},
      {with("sensors", {{"name", "x"}}), "world.sensors"},
      {with("sensors", {{{"name", "level"}, {"topic", "/level"}}}), "world.sensors[0].type"},
      {with("sensors", {{{"name", "a b"}, {"topic", "/l"}, {"type", "std_msgs/Float32"}}}), "world.sensors[0].name"},
      {with("sensors", {{{"name", "l"}, {"topic", "/cmd_vel"}, {"type", "geometry_msgs/Twist"}}}), "world.sensors[0].topic"},
      {with("sensors", {{{"name", "l"}, {"topic", "/odom"}, {"type", "std_msgs/Float32"}}}), "world.sensors[0].type"},
      {with("sensors", {{{"name", "l"}, {"topic", "/l"}, {"type", "std_msgs/Float32"}, {"unit", "V"}}}),
       "world.sensors[0].unit"},
      {with("sensors", {{{"name", "l"}, {"topic", "/l"}, {"type", "std_msgs/Float32"}},
                        {{"name", "l"}, {"topic", "/m"}, {"type", "std_msgs/Float32"}}}),
       "world.sensors[1].name"},
  };
  for (const auto& c : cases) {
    auto r = parse_robot_world(c.doc, "world");
    ASSERT_FALSE(r) << c.doc.dump();
    EXPECT_EQ(r.error().path, c.path) << c.doc.dump() << " -> " << r.error().what();
    EXPECT_FALSE(r.error().message.empty());
  }
}

// A plain rosbridge client: reads on a thread of its own, keeps what arrives.
class Client {
 public:
  explicit Client(unsigned short port) : ws_(ioc_) {
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws_.handshake("127.0.0.1", "/");
    read();
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~Client() {
    net::post(ioc_, [this] { beast::get_lowest_layer(ws_).close(); });
    thread_.join();
  }
  void send(const json& op) { send_text(op.dump()); }
  void send_text(std::string text) {
    std::promise<void> sent;
    net::post(ioc_, [&] {
      text_ = std::move(text);
      ws_.async_write(net::buffer(text_), [&](beast::error_code, std::size_t) { sent.set_value(); });
    });
    sent.get_future().wait();
  }
  // What arrives within the window (and was not taken before).
  std::vector<json> read_for(std::chrono::milliseconds window) {
    std::this_thread::sleep_for(window);
    std::lock_guard lock(mutex_);
    return std::exchange(frames_, {});
  }

 private:
  void read() {
    ws_.async_read(buffer_, [this](beast::error_code ec, std::size_t) {
      if (ec) return;
      {
        std::lock_guard lock(mutex_);
        frames_.push_back(json::parse(beast::buffers_to_string(buffer_.data())));
      }
      buffer_.consume(buffer_.size());
      read();
    });
  }

  net::io_context ioc_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::string text_;
  std::mutex mutex_;
  std::vector<json> frames_;
  std::thread thread_;
};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = std::make_unique<RosbridgeServer>(ioc_, "127.0.0.1", 0);
    server_->advertise("/chatter", "std_msgs/String");
    guard_.emplace(ioc_.get_executor());
    thread_ = std::thread([this] { ioc_.run(); });
  }
  void TearDown() override {
    net::post(ioc_, [this] { server_.reset(); });
    guard_.reset();
    thread_.join();
  }
  // n messages at once, on the server's thread.
  void burst(int n) {
    net::post(ioc_, [this, n] {
      for (int i = 0; i < n; ++i) server_->publish("/chatter", {{"data", std::to_string(i)}});
    });
  }
  net::io_context ioc_;
  std::unique_ptr<RosbridgeServer> server_;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> guard_;
  std::thread thread_;
};

std::vector<std::string> data_of(const std::vector<json>& frames) {
  std::vector<std::string> out;
  for (const auto& f : frames)
    if (f["op"] == "publish") out.push_back(f["msg"]["data"]);
  return out;
}

TEST_F(ServerTest, ThrottleWithoutQueueKeepsTheFirstOfEachWindow) {
  Client c(server_->port());
  c.send(subscribe_op("/chatter", "std_msgs/String", 300, 0, "a"));
  std::this_thread::sleep_for(100ms);
  burst(10);
  EXPECT_EQ(data_of(c.read_for(600ms)), std::vector<std::string>{"0"});
}

TEST_F(ServerTest, AQueueHoldsTheNewestAndSendsThemAtTheThrottleRate) {
  Client c(server_->port());
  c.send(subscribe_op("/chatter", "std_msgs/String", 150, 3, "a"));
  std::this_thread::sleep_for(100ms);
  burst(10);
  EXPECT_EQ(data_of(c.read_for(900ms)), (std::vector<std::string>{"0", "7", "8", "9"}));
}

TEST_F(ServerTest, NoOptionsSendEveryMessage) {
  Client c(server_->port());
  c.send(subscribe_op("/chatter", "", 0, 0));
  std::this_thread::sleep_for(100ms);
  burst(50);
  EXPECT_EQ(data_of(c.read_for(500ms)).size(), 50U);
}

TEST_F(ServerTest, UnknownOpsAndBadRequestsAreAnsweredWithAStatusAndTheConnectionStays) {
  Client c(server_->port());
  c.send({{"op", "teleport"}, {"id", "t1"}});
  c.send(subscribe_op("/chatter", "geometry_msgs/Twist", 0, 0, "wrong"));
  c.send(call_service_op("/nope", json::object(), "s1"));
  auto frames = c.read_for(300ms);
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[0]["op"], "status");
  EXPECT_EQ(frames[0]["level"], "error");
  EXPECT_EQ(frames[0]["id"], "t1");
  EXPECT_NE(frames[0]["msg"].get<std::string>().find("Unknown operation: teleport"), std::string::npos);
  EXPECT_EQ(frames[1]["op"], "status");
  EXPECT_EQ(frames[1]["id"], "wrong");
  EXPECT_EQ(frames[2]["op"], "service_response");
  EXPECT_EQ(frames[2]["result"], false);
  EXPECT_EQ(frames[2]["id"], "s1");
  // Still served.
  c.send(subscribe_op("/chatter", "std_msgs/msg/String", 0, 0));
  std::this_thread::sleep_for(100ms);
  burst(2);
  EXPECT_EQ(data_of(c.read_for(300ms)).size(), 2U);
}

// An action the server offers: goals kept until the test answers them, cancels finished canceled.
class ActionTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerTest::SetUp();
    std::promise<void> added;
    net::post(ioc_, [&] {
      RosbridgeServer::ActionHandlers h;
      h.on_goal = [this](const RosbridgeServer::GoalPtr& g) { goals_.push_back(g); };
      h.on_cancel = [this](const RosbridgeServer::GoalPtr& g) {
        ++cancelled_;
        g->finish(GoalStatus::canceled, {{"success", false}});
      };
      server_->add_action("/fib", "example_interfaces/action/Fibonacci", std::move(h));
      added.set_value();
    });
    added.get_future().wait();
  }
  // Runs f on the server's thread and waits for it.
  template <class F>
  void on_server(F f) {
    std::promise<void> done;
    net::post(ioc_, [&] {
      f();
      done.set_value();
    });
    done.get_future().wait();
  }
  std::vector<RosbridgeServer::GoalPtr> goals_;  // the server's thread only
  int cancelled_ = 0;
};

TEST_F(ActionTest, AGoalGetsFeedbackWhenAskedAndExactlyOneResult) {
  Client c(server_->port());
  c.send(send_action_goal_op("/fib", "example_interfaces/Fibonacci", {{"order", 3}}, "g1", true));
  c.send(send_action_goal_op("/fib", "example_interfaces/action/Fibonacci", {{"order", 4}}, "g2", false));
  std::this_thread::sleep_for(100ms);
  on_server([&] {
    ASSERT_EQ(goals_.size(), 2U);
    EXPECT_EQ(goals_[0]->args(), json({{"order", 3}}));
    for (auto& g : goals_) g->feedback({{"partial", {0, 1}}});
    for (auto& g : goals_) g->finish(GoalStatus::succeeded, {{"sequence", {0, 1, 1}}});
    for (auto& g : goals_) g->finish(GoalStatus::aborted, json::object());  // dropped: one result per goal
    for (auto& g : goals_) g->feedback({{"late", true}});                   // dropped too
  });
  auto frames = c.read_for(200ms);
  ASSERT_EQ(frames.size(), 3U) << json(frames).dump();
  EXPECT_EQ(frames[0], action_feedback_op("/fib", "g1", {{"partial", {0, 1}}}));  // g2 asked for none
  EXPECT_EQ(frames[1], action_result_op("/fib", "g1", {{"sequence", {0, 1, 1}}}, GoalStatus::succeeded, true));
  EXPECT_EQ(frames[2]["id"], "g2");
  EXPECT_EQ(frames[2]["status"], 4);
  on_server([&] { EXPECT_EQ(server_->goals("/fib"), 2U); });
}

TEST_F(ActionTest, ACancelOrTheClientGoingCancelsOnlyGoalsStillRunning) {
  {
    Client c(server_->port());
    c.send(send_action_goal_op("/fib", "", json::object(), "a", true));
    c.send(send_action_goal_op("/fib", "", json::object(), "b", true));
    c.send(send_action_goal_op("/fib", "", json::object(), "done", true));
    std::this_thread::sleep_for(100ms);
    on_server([&] { goals_.at(2)->finish(GoalStatus::succeeded, json::object()); });
    c.send(cancel_action_goal_op("/fib", "a"));
    c.send(cancel_action_goal_op("/fib", "done"));  // finished: nothing to cancel
    c.send(cancel_action_goal_op("/fib", "never"));
    auto frames = c.read_for(200ms);
    ASSERT_EQ(frames.size(), 2U) << json(frames).dump();
    EXPECT_EQ(frames[0]["id"], "done");
    EXPECT_EQ(frames[1], action_result_op("/fib", "a", {{"success", false}}, GoalStatus::canceled, true));
    on_server([&] {
      EXPECT_EQ(cancelled_, 1);
      EXPECT_EQ(server_->cancels("/fib"), 3U);
    });
  }  // the client goes with "b" running: the robot stops it
  std::this_thread::sleep_for(200ms);
  on_server([&] {
    EXPECT_EQ(cancelled_, 2);
    EXPECT_TRUE(goals_.at(1)->done());
    EXPECT_TRUE(goals_.at(1)->cancel_requested());
  });
}

TEST_F(ActionTest, GoalsTheServerCannotRunGetAResultFalseSayingWhy) {
  Client c(server_->port());
  c.send(send_action_goal_op("/nope", "", json::object(), "unknown", true));
  c.send(send_action_goal_op("/fib", "nav2_msgs/action/NavigateToPose", json::object(), "type", true));
  c.send(send_action_goal_op("/fib", "", json::array({1}), "args", true));
  c.send(send_action_goal_op("/fib", "", json::object(), "twice", true));
  c.send(send_action_goal_op("/fib", "", json::object(), "twice", true));
  c.send({{"op", "send_action_goal"}, {"id", "noname"}});
  c.send({{"op", "send_action_goal"}, {"id", 7}, {"action", "/fib"}});
  auto frames = c.read_for(300ms);
  ASSERT_EQ(frames.size(), 6U) << json(frames).dump();
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"unknown", "Action /nope does not exist"},
      {"type", "has type example_interfaces/action/Fibonacci, not nav2_msgs/action/NavigateToPose"},
      {"args", "args: expected an object"}};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(frames[i]["op"], "action_result");
    EXPECT_EQ(frames[i]["id"], expected[i].first);
    EXPECT_EQ(frames[i]["result"], false);
    EXPECT_NE(frames[i]["values"].get<std::string>().find(expected[i].second), std::string::npos) << frames[i].dump();
  }
  // The second goal under a running goal's id is refused by a status, not a result: that id's one
  // result is the running goal's.
  EXPECT_EQ(frames[3]["op"], "status");
  EXPECT_EQ(frames[3]["id"], "twice");
  EXPECT_NE(frames[3]["msg"].get<std::string>().find("with id twice is running"), std::string::npos);
  EXPECT_EQ(frames[4]["op"], "status");
  EXPECT_EQ(frames[4]["id"], "noname");
  EXPECT_EQ(frames[5]["op"], "status");
  on_server([&] { EXPECT_EQ(goals_.size(), 1U); });
}

// Replies are never dropped for a client that reads slowly (only topic messages are), and a frame
// nested too deep to copy safely is refused, the server staying up.
TEST_F(ActionTest, EveryGoalOfABurstGetsItsResultAndDeepFramesAreRefused) {
  Client c(server_->port());
  for (int i = 0; i < 2000; ++i) c.send(send_action_goal_op("/nope", "", json::object(), std::to_string(i), false));
  std::string deep = R"({"op":"send_action_goal","id":"deep","action":"/fib","args":{"a":)";
  deep += std::string(30000, '[') + std::string(30000, ']') + "}}";
  c.send_text(deep);
  auto frames = c.read_for(1500ms);
  std::size_t results = 0;
  for (const auto& f : frames) results += f["op"] == "action_result" ? 1U : 0U;
  EXPECT_EQ(results, 2000U);
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back()["op"], "status");
  EXPECT_NE(frames.back()["msg"].get<std::string>().find("nested deeper than 100 levels"), std::string::npos)
      << frames.back().dump();
  c.send(send_action_goal_op("/nope", "", json::object(), "after", false));
  auto after = c.read_for(200ms);
  ASSERT_EQ(after.size(), 1U);
  EXPECT_EQ(after[0]["id"], "after");
}

// The bridge's side: RobotLink sends goals, follows their feedback and results, cancels, and
// cancels whatever still runs when it closes. This robot has no /cmd_vel or odometry: its skills
// are actions.
TEST_F(ActionTest, TheLinkFollowsItsGoalsAndCancelsWhatRunsWhenItCloses) {
  LinkSettings settings;
  settings.url = "ws://127.0.0.1:" + std::to_string(server_->port());
  settings.odom = settings.enemies = settings.health = settings.cmd_vel = {};
  auto link = std::make_unique<RobotLink>(settings, RobotLink::Handlers{});
  const auto deadline = Clock::now() + 5s;
  while (link->status().state != LinkState::connected && Clock::now() < deadline) std::this_thread::sleep_for(10ms);
  ASSERT_EQ(link->status().state, LinkState::connected);
  EXPECT_FALSE(link->command({1.0, 0.0})) << "no /cmd_vel to drive";

  auto id = link->send_goal("/fib", "example_interfaces/action/Fibonacci", {{"order", 3}});
  ASSERT_TRUE(id) << id.error().what();
  auto wait_goals = [&](std::size_t n) {
    const auto until = Clock::now() + 2s;
    std::size_t have = 0;
    while (Clock::now() < until) {
      on_server([&] { have = goals_.size(); });
      if (have >= n) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  };
  ASSERT_TRUE(wait_goals(1));
  auto g = link->goal(id.value());
  ASSERT_TRUE(g);
  EXPECT_EQ(g->state, GoalState::sent);
  on_server([&] {
    EXPECT_EQ(goals_[0]->args(), json({{"order", 3}}));
    goals_[0]->feedback({{"partial", {0}}});
  });
  g = link->wait_for_goal(id.value(), g->updates, Clock::now() + 2s);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->state, GoalState::accepted);
  EXPECT_EQ(g->feedbacks, 1U);
  EXPECT_EQ(g->values, json({{"partial", {0}}}));
  on_server([&] { goals_[0]->finish(GoalStatus::succeeded, {{"sequence", {0, 1, 1}}}); });
  g = link->wait_for_goal(id.value(), g->updates, Clock::now() + 2s);
  EXPECT_EQ(g->state, GoalState::finished);
  EXPECT_EQ(g->status, GoalStatus::succeeded);
  EXPECT_EQ(g->values, json({{"sequence", {0, 1, 1}}}));
  EXPECT_FALSE(link->cancel_goal(id.value())) << "finished: nothing to cancel";

  // A cancel: the robot finishes the goal canceled.
  auto second = link->send_goal("/fib", "", json::object());
  ASSERT_TRUE(wait_goals(2));
  EXPECT_TRUE(link->cancel_goal(second.value()));
  EXPECT_EQ(link->goal(second.value())->state, GoalState::canceling);
  g = link->wait_for_goal(second.value(), link->goal(second.value())->updates, Clock::now() + 2s);
  EXPECT_EQ(g->state, GoalState::finished);
  EXPECT_EQ(g->status, GoalStatus::canceled);

  // A goal the robot cannot run: failed, saying why.
  auto unknown = link->send_goal("/nope", "", json::object());
  g = link->wait_for_goal(unknown.value(), 0, Clock::now() + 2s);
  EXPECT_EQ(g->state, GoalState::failed);
  EXPECT_NE(g->values.get<std::string>().find("does not exist"), std::string::npos);

  // Results the link cannot use are refused and leave it working: one for no goal under way (it
  // once deadlocked the link, and every request that asked it), one of the wrong shape (a goal
  // whose end is unknown has failed, not succeeded).
  auto shaky = link->send_goal("/fib", "", json::object());
  ASSERT_TRUE(wait_goals(3));
  on_server([&] {
    server_->send_raw(action_result_op("/fib", "nope", json::object(), GoalStatus::succeeded, true).dump());
    server_->send_raw(R"({"op": "action_result", "action": "/fib", "id": ")" + shaky.value() +
                      R"(", "values": {}, "result": "false"})");
  });
  g = link->wait_for_goal(shaky.value(), link->goal(shaky.value())->updates, Clock::now() + 2s);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->state, GoalState::failed);
  EXPECT_EQ(link->status().state, LinkState::connected);

  // Closing with a goal running sends its cancel before the link goes.
  auto third = link->send_goal("/fib", "", json::object());
  ASSERT_TRUE(wait_goals(4));
  std::size_t cancels_before = 0;
  on_server([&] { cancels_before = server_->cancels("/fib"); });
  link.reset();
  std::this_thread::sleep_for(100ms);
  on_server([&] {
    EXPECT_EQ(server_->cancels("/fib"), cancels_before + 1) << "a cancel_action_goal, not only the client going";
    EXPECT_TRUE(goals_[3]->done());
  });
}

}  // namespace
}  // namespace sanrl::robot_bridge
