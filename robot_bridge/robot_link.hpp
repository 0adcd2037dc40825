#pragma once
// The link to one robot: a rosbridge v2 client over a Beast WebSocket, on a thread of its
// own. It subscribes to the robot's odometry, enemy detections and health, advertises the
// velocity command topic, keeps the latest of each message with the time it arrived, and
// reconnects with backoff when the robot goes away. Frames it cannot use are counted and
// logged, never acted on.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"
#include "robot_bridge/rosbridge.hpp"
#include "sim/controllers.hpp"

namespace sanrl::robot_bridge {

using Clock = std::chrono::steady_clock;

struct TopicSetting {
  std::string topic;
  std::string type;
};

// A sensor read from a field of a topic's messages (docs/algorithm.md §6): the number there,
// or 1 and 0 for a boolean, so that a Bool topic read through the boolean activator is a boolean
// condition. One binding for both kinds; issue 20's conditions and modules on any robot extend it.
struct SensorTopic {
  std::string name;      // the sensor a network's condition names
  TopicSetting topic;
  std::string field = "data";  // ros2 topic echo --field style: "percentage", "pose.pose.position.x"
  double max_age = 1.0;  // s: an older reading (or none yet) pauses the episode with the robot stopped
  std::string ros1_field;  // read when field is not in the message: ROS 1's spelling ("clock.secs")
};

// A ROS 1 actionlib server the link talks to over its topics (rosbridge.hpp): it advertises
// <ns>/goal and <ns>/cancel and subscribes to <ns>/status, <ns>/feedback and <ns>/result.
struct ActionlibServer {
  std::string ns;           // "/move_base"
  std::string action_type;  // "move_base_msgs/MoveBaseAction", in any spelling
};

// Everything about reaching a robot: per agent, from its world document. A topic left empty is
// not used (a robot whose skills are actions may have no /cmd_vel for the bridge to drive).
struct LinkSettings {
  std::string url = "ws://127.0.0.1:9090";
  TopicSetting odom{"/odom", "nav_msgs/Odometry"};
  TopicSetting enemies{"/sanrl/enemies", "geometry_msgs/PoseArray"};
  TopicSetting health{"/sanrl/health", "std_msgs/Float32"};
  TopicSetting cmd_vel{"/cmd_vel", "geometry_msgs/Twist"};
  std::vector<SensorTopic> sensors;  // besides the navigation task's own
  std::vector<ActionlibServer> actionlib;  // ROS 1 action servers goals go to
  std::vector<TopicSetting> publishes;     // topics the bridge advertises and publishes on
  int throttle_rate = 0;  // ms between messages of a subscription (rosbridge subscribe option)
  int queue_length = 1;   // messages rosbridge may hold for the subscription
  double reconnect_min = 0.1;  // s: first retry after a lost link, doubling up to
  double reconnect_max = 5.0;  // s
};

// A goal sent to one of the robot's skills, as last heard: sent; accepted once feedback (or an
// actionlib status saying it is active) comes; canceling once a cancel went out; finished with
// the skill's final status; failed when rosbridge could not run it at all (result false); lost
// when the link went down under it. A skill is a ROS 2 action (rosbridge 2.x's action ops), a
// ROS 1 actionlib action (over its topics), or a service call, which cannot be cancelled: its
// cancel finishes it canceled here at once, and its response is ignored. (A topic module's
// progress is its world's, with kind topic.)
enum class GoalState { sent, accepted, canceling, finished, failed, lost };
const char* to_string(GoalState s);
enum class GoalKind { action, actionlib, service, topic };
const char* to_string(GoalKind k);
struct GoalProgress {
  GoalKind kind = GoalKind::action;
  std::string action;  // the action, the actionlib namespace, the service or the topic
  GoalState state = GoalState::sent;
  GoalStatus status = GoalStatus::unknown;  // the result's, once finished
  nlohmann::json values;                    // the result's values (or why it failed), else the last feedback
  std::size_t feedbacks = 0;
  std::size_t updates = 0;  // counts every change heard of (wait_for_goal waits for the next)
  bool cancel_sent_after_loss = false;  // lost with the link: cancelled again once it is back
  Clock::time_point sent_at{}, updated_at{};
  [[nodiscard]] bool active() const {
    return state == GoalState::sent || state == GoalState::accepted || state == GoalState::canceling;
  }
};

enum class LinkState { connecting, connected, disconnected, closed };
const char* to_string(LinkState s);

struct LinkStatus {
  LinkState state = LinkState::connecting;
  std::string error;           // why the last connection ended or failed
  std::uint64_t connects = 0;  // successful connections so far
  double since = 0;            // wall time (s since the epoch) of the last change
};

// What the robot last said, with when it arrived (steady clock).
struct RobotSnapshot {
  std::optional<Odometry> odom;
  Clock::time_point odom_received{};
  std::uint64_t odom_seq = 0;  // counts fresh odometry messages
  std::vector<sim::Vec2> enemies;
  Clock::time_point enemies_received{};
  std::optional<double> health;
  std::vector<std::optional<double>> sensors;  // by LinkSettings::sensors, the latest reading
  std::vector<Clock::time_point> sensors_received;
  std::uint64_t sensor_seq = 0;  // counts messages that gave a sensor a reading
};

class RobotLink {
 public:
  struct Handlers {
    std::function<void(const LinkStatus&)> on_status;  // from the link's thread
    // A frame the link refused: kind is malformed_frame, unknown_op, bad_message,
    // stale_stamp or unsupported_op; detail says what was wrong.
    std::function<void(std::string_view kind, const std::string& detail)> on_fault;
    std::function<void(std::string_view level, const std::string& line)> log;
    // Seconds from the odometry message a command was computed from arriving to the
    // command leaving (written to the socket).
    std::function<void(double seconds)> on_command_latency;
  };

  // Starts connecting at once.
  RobotLink(LinkSettings settings, Handlers handlers);
  // Stops the robot (a zero Twist, if connected) and closes the link.
  ~RobotLink();
  RobotLink(const RobotLink&) = delete;
  RobotLink& operator=(const RobotLink&) = delete;

  [[nodiscard]] const LinkSettings& settings() const { return settings_; }
  [[nodiscard]] LinkStatus status() const;
  [[nodiscard]] RobotSnapshot snapshot() const;

  // Waits until odometry newer than seq arrives, the deadline passes, or interrupt();
  // returns the snapshot then.
  RobotSnapshot wait_for_odom(std::uint64_t seq, Clock::time_point deadline);
  // The same for a sensor's reading newer than sensor_seq.
  RobotSnapshot wait_for_sensors(std::uint64_t seq, Clock::time_point deadline);
  // Publishes a Twist; computed_from is when the odometry it answers arrived (for the
  // latency measure). False when the link is down.
  bool command(const sim::VelocityCommand& c, std::optional<Clock::time_point> computed_from = std::nullopt);
  // Calls a rosbridge service and waits for its response's values.
  agent::Result<nlohmann::json> call_service(const std::string& service, const nlohmann::json& args,
                                             std::chrono::milliseconds timeout);
  // Sends a goal to an action (asking for feedback); returns its id, or an error when the link is
  // down. Its progress is goal(id). Every goal still active is cancelled when the link closes.
  agent::Result<std::string> send_goal(const std::string& action, const std::string& action_type,
                                       const nlohmann::json& goal);
  // Sends a goal to a ROS 1 actionlib server listed in the settings (on <ns>/goal); the same.
  agent::Result<std::string> send_actionlib_goal(const std::string& ns, const nlohmann::json& goal);
  // Calls a service without waiting: its response finishes the goal it returns, succeeded unless
  // the response says {"success": false} (std_srvs/Trigger and SetBool) or the call failed.
  agent::Result<std::string> start_service_call(const std::string& service, const nlohmann::json& args);
  // Publishes msg on a topic listed in the settings' publishes; false when the link is down.
  bool publish(const std::string& topic, const nlohmann::json& msg);
  // The same for a message that must reach the robot (a topic module's stop): with the link
  // down it is kept, the latest per topic, and sent first thing once the link is back.
  void publish_or_keep(const std::string& topic, const nlohmann::json& msg);
  // Asks the robot to cancel a goal still active; false if it is not (or the link is down).
  bool cancel_goal(const std::string& id);
  // The goal's progress (the latest 256 goals are kept).
  [[nodiscard]] std::optional<GoalProgress> goal(const std::string& id) const;
  // Waits until goal id is heard of again (feedback, a result, lost), the deadline passes, or
  // interrupt(); returns its progress then.
  std::optional<GoalProgress> wait_for_goal(const std::string& id, std::size_t seen_updates, Clock::time_point deadline);
  // Wakes every waiter (a cancelled run).
  void interrupt();

 private:
  struct Impl;
  LinkSettings settings_;
  std::shared_ptr<Impl> impl_;
};

// The start of every robot episode: waits for the link (a robot still connecting, or restarting),
// then calls the reset service (none when empty) with the seed, if given. Returns when it asked
// and the odometry count just before, so that the world takes only what arrives after; nullopt
// once cancelled. A link lost meanwhile is waited for again; the service failing on a live link
// throws, saying so.
struct RobotReset {
  Clock::time_point asked;
  std::uint64_t odom_seq = 0;
};
std::optional<RobotReset> reset_robot(RobotLink& link, const std::string& service, std::optional<std::uint64_t> seed,
                                      double timeout, const std::function<bool()>& cancelled);

// A ws:// URL checked and split (Boost.URL); errors say what is wrong with it.
struct WsEndpoint {
  std::string host, port, target;
};
agent::Result<WsEndpoint> parse_ws_url(std::string_view url);

}  // namespace sanrl::robot_bridge
