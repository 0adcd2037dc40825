#pragma once
// The rosbridge v2 protocol (RobotWebTools' ROSBRIDGE_PROTOCOL.md) as values: the
// operations a client and a server exchange, and the four ROS messages the navigation
// world needs, decoded with their shape checked. Pure functions, no I/O.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"
#include "sim/controllers.hpp"

namespace sanrl::robot_bridge {


// A ROS time: ROS 1 writes {"secs","nsecs"}, ROS 2 {"sec","nanosec"}; both are read.
struct Stamp {
  std::int64_t sec = 0;
  std::uint32_t nanosec = 0;
  [[nodiscard]] double seconds() const { return static_cast<double>(sec) + nanosec * 1e-9; }
  friend auto operator<=>(const Stamp&, const Stamp&) = default;
};
enum class StampStyle { ros1, ros2 };

// nav_msgs/Odometry: the pose in the odometry frame (heading = yaw of the quaternion).
struct Odometry {
  std::optional<Stamp> stamp;
  sim::Pose pose;
};

// "nav_msgs/Odometry" and ROS 2's "nav_msgs/msg/Odometry" name the same type (and so do
// "pkg/srv/Name" and "pkg/action/Name" their ROS 1 spellings).
bool same_ros_type(const std::string& a, const std::string& b);

// An incoming frame, split into op and fields; errors say what is wrong with the frame.
struct Frame {
  std::string op;
  nlohmann::json body;  // the whole frame
};
// Not JSON, not an object, no string "op", or nested deeper than k_max_frame_depth (no ROS
// message is): the frame is malformed.
inline constexpr std::size_t k_max_frame_depth = 100;
agent::Result<Frame> parse_frame(std::string_view text);

// Messages, checked for the fields the bridge reads (other fields are ignored, as ROS
// message types grow). Errors name the field: `pose.pose.position.x: expected a number`.
agent::Result<Odometry> parse_odometry(const nlohmann::json& msg);
agent::Result<std::vector<sim::Vec2>> parse_pose_array(const nlohmann::json& msg);  // positions
agent::Result<double> parse_float32(const nlohmann::json& msg);
// The reading at a field path of a message, as `ros2 topic echo --field` names it ("data",
// "percentage", "pose.pose.position.x", "ranges.0": a number indexes an array): a number, or
// 1 and 0 for a boolean (a std_msgs/Bool is a sensor too).
agent::Result<double> parse_field_reading(const nlohmann::json& msg, std::string_view field);
// Whether a field path is well formed: segments of letters, digits and _, between dots.
bool valid_field_path(std::string_view field);
agent::Result<sim::VelocityCommand> parse_twist(const nlohmann::json& msg);  // linear.x, angular.z
agent::Result<std::optional<Stamp>> parse_header_stamp(const nlohmann::json& msg);

nlohmann::json stamp_json(Stamp stamp, StampStyle style);
nlohmann::json odometry_message(const sim::Pose& pose, const sim::VelocityCommand& twist, Stamp stamp, StampStyle style,
                      std::uint32_t seq);
nlohmann::json pose_array_message(const std::vector<sim::Vec2>& positions, Stamp stamp, StampStyle style, std::uint32_t seq);
nlohmann::json float32_message(double value);
nlohmann::json twist_message(const sim::VelocityCommand& command);

// Operations (only the fields each needs; ids let replies be matched).
nlohmann::json advertise_op(std::string_view topic, std::string_view type, std::string_view id = {});
nlohmann::json unadvertise_op(std::string_view topic, std::string_view id = {});
nlohmann::json publish_op(std::string_view topic, nlohmann::json msg);
nlohmann::json subscribe_op(std::string_view topic, std::string_view type, int throttle_rate_ms, int queue_length,
                  std::string_view id = {});
nlohmann::json unsubscribe_op(std::string_view topic, std::string_view id = {});
nlohmann::json call_service_op(std::string_view service, nlohmann::json args, std::string_view id);
nlohmann::json service_response_op(std::string_view service, std::string_view id, nlohmann::json values, bool result);
nlohmann::json status_op(std::string_view level, std::string_view msg, std::string_view id = {});

// ROS 2 actions, as rosbridge 2.x carries them (ROSBRIDGE_PROTOCOL.md, "Actions"): the client
// sends a goal under an id and may cancel it; the server sends feedback (only when the goal
// asked for it) and exactly one result. A result with `result: true` is a final status;
// `result: false` means the bridge could not run the goal at all, and values is why.
// action_msgs/msg/GoalStatus, as action_result's status carries it.
enum class GoalStatus : int { unknown = 0, accepted = 1, executing = 2, canceling = 3, succeeded = 4, canceled = 5, aborted = 6 };
const char* to_string(GoalStatus s);
nlohmann::json send_action_goal_op(std::string_view action, std::string_view action_type, nlohmann::json args,
                                   std::string_view id, bool feedback);
nlohmann::json cancel_action_goal_op(std::string_view action, std::string_view id);
nlohmann::json action_feedback_op(std::string_view action, std::string_view id, nlohmann::json values);
nlohmann::json action_result_op(std::string_view action, std::string_view id, nlohmann::json values, GoalStatus status,
                                bool result);

// ROS 1 actionlib, which runs over five plain topics under the action server's namespace:
// goal and cancel from the client, status, feedback and result from the server
// (actionlib's "Detailed Description"). The action's type in any spelling
// (move_base_msgs/MoveBaseAction, move_base_msgs/MoveBase, move_base_msgs/action/MoveBase)
// gives each topic's message type: part "Goal" gives move_base_msgs/MoveBaseActionGoal.
std::string actionlib_message_type(std::string_view action_type, std::string_view part);
inline constexpr std::string_view k_goal_id_type = "actionlib_msgs/GoalID";
inline constexpr std::string_view k_goal_status_array_type = "actionlib_msgs/GoalStatusArray";
// actionlib_msgs/GoalStatus's codes as the ROS 2 status they mean: PENDING and ACTIVE are
// accepted, PREEMPTING and RECALLING canceling, SUCCEEDED succeeded, PREEMPTED and RECALLED
// canceled, ABORTED, REJECTED and LOST aborted; another code is unknown.
GoalStatus from_actionlib_status(int code);
// The <Name>ActionGoal a client publishes on <ns>/goal, and the GoalID on <ns>/cancel.
nlohmann::json actionlib_goal_message(std::string_view id, nlohmann::json goal);
nlohmann::json actionlib_cancel_message(std::string_view id);

}  // namespace sanrl::robot_bridge
