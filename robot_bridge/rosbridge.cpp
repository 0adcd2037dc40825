#include "robot_bridge/rosbridge.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string>

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {

using agent::Error;

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

// The object at msg[key], or an error naming the path.
agent::Result<const json*> field(const json& msg, const std::string& path, std::string_view key) {
  if (!msg.is_object()) return Error{path.empty() ? "(message)" : path, "expected an object"};
  auto it = msg.find(key);
  if (it == msg.end()) return Error{child(path, key), "missing"};
  return &*it;
}

agent::Result<double> number(const json& msg, const std::string& path, std::string_view key) {
  auto f = field(msg, path, key);
  if (!f) return f.error();
  const json& v = *f.value();
  if (!v.is_number()) return Error{child(path, key), "expected a number"};
  const double d = v.get<double>();
  if (!std::isfinite(d)) return Error{child(path, key), "must be finite"};
  return d;
}

agent::Result<const json*> object(const json& msg, const std::string& path, std::string_view key) {
  auto f = field(msg, path, key);
  if (!f) return f.error();
  if (!f.value()->is_object()) return Error{child(path, key), "expected an object"};
  return f;
}

agent::Result<sim::Vec2> point(const json& msg, const std::string& path) {
  auto x = number(msg, path, "x");
  if (!x) return x.error();
  auto y = number(msg, path, "y");
  if (!y) return y.error();
  return sim::Vec2{x.value(), y.value()};
}

// The yaw of a quaternion (rotation about z).
agent::Result<double> yaw(const json& q, const std::string& path) {
  double c[4];
  const char* keys[] = {"x", "y", "z", "w"};
  for (int i = 0; i < 4; ++i) {
    auto v = number(q, path, keys[i]);
    if (!v) return v.error();
    c[i] = v.value();
  }
  const double n = c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3];
  if (n < 1e-12) return Error{path, "not a rotation (zero quaternion)"};
  // atan2(2(wz + xy), w² + x² − y² − z²): the same for any scale of q.
  return std::atan2(2 * (c[3] * c[2] + c[0] * c[1]), c[3] * c[3] + c[0] * c[0] - c[1] * c[1] - c[2] * c[2]);
}

template <class Int>
agent::Result<Int> integer(const json& msg, const std::string& path, std::string_view key, Int lo, Int hi) {
  auto f = field(msg, path, key);
  if (!f) return f.error();
  const json& v = *f.value();
  if (!v.is_number_integer()) return Error{child(path, key), "expected an integer"};
  if (v.is_number_unsigned() ? v.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)
                             : v.get<std::int64_t>() < static_cast<std::int64_t>(lo) ||
                                   v.get<std::int64_t>() > static_cast<std::int64_t>(hi))
    return Error{child(path, key), "out of range"};
  return static_cast<Int>(v.get<std::int64_t>());
}

}  // namespace

namespace {
// Whether JSON text nests arrays and objects deeper than limit (strings skipped). A frame nested
// 30,000 deep parses, but copying or printing it recurses as deep and overflows the stack.
bool nested_deeper_than(std::string_view text, std::size_t limit) {
  std::size_t depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return true;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return false;
}
}  // namespace

namespace {
std::string canonical_type(const std::string& t) {
  // pkg/msg/Name (srv, action) -> pkg/Name
  const auto first = t.find('/');
  if (first == std::string::npos) return t;
  const auto second = t.find('/', first + 1);
  if (second == std::string::npos) return t;
  const auto middle = t.substr(first + 1, second - first - 1);
  if (middle == "msg" || middle == "srv" || middle == "action") return t.substr(0, first) + t.substr(second);
  return t;
}
}  // namespace

bool same_ros_type(const std::string& a, const std::string& b) { return canonical_type(a) == canonical_type(b); }

agent::Result<Frame> parse_frame(std::string_view text) {
  if (nested_deeper_than(text, k_max_frame_depth))
    return Error{"", "nested deeper than " + std::to_string(k_max_frame_depth) + " levels"};
  json body = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (body.is_discarded()) return Error{"", "not JSON"};
  if (!body.is_object()) return Error{"", "not a JSON object"};
  auto op = body.find("op");
  if (op == body.end() || !op->is_string()) return Error{"op", "missing (every rosbridge message has a string \"op\")"};
  return Frame{op->get<std::string>(), std::move(body)};
}

agent::Result<std::optional<Stamp>> parse_header_stamp(const json& msg) {
  if (!msg.is_object()) return Error{"(message)", "expected an object"};
  auto h = msg.find("header");
  if (h == msg.end()) return std::optional<Stamp>{};  // a header-less publisher: receipt time only
  if (!h->is_object()) return Error{"header", "expected an object"};
  auto s = h->find("stamp");
  if (s == h->end()) return std::optional<Stamp>{};
  if (!s->is_object()) return Error{"header.stamp", "expected an object"};
  const bool ros1 = s->contains("secs"), ros2 = s->contains("sec");
  if (ros1 == ros2) return Error{"header.stamp", "expected {secs, nsecs} (ROS 1) or {sec, nanosec} (ROS 2)"};
  auto sec = integer<std::int64_t>(*s, "header.stamp", ros1 ? "secs" : "sec", std::numeric_limits<std::int64_t>::min(),
                                   std::numeric_limits<std::int64_t>::max());
  if (!sec) return sec.error();
  auto ns = integer<std::uint32_t>(*s, "header.stamp", ros1 ? "nsecs" : "nanosec", 0, 999'999'999);
  if (!ns) return ns.error();
  return std::optional<Stamp>{Stamp{sec.value(), ns.value()}};
}

agent::Result<Odometry> parse_odometry(const json& msg) {
  auto stamp = parse_header_stamp(msg);
  if (!stamp) return stamp.error();
  auto outer = object(msg, "", "pose");
  if (!outer) return outer.error();
  auto pose = object(*outer.value(), "pose", "pose");
  if (!pose) return pose.error();
  auto position = object(*pose.value(), "pose.pose", "position");
  if (!position) return position.error();
  auto p = point(*position.value(), "pose.pose.position");
  if (!p) return p.error();
  auto orientation = object(*pose.value(), "pose.pose", "orientation");
  if (!orientation) return orientation.error();
  auto heading = yaw(*orientation.value(), "pose.pose.orientation");
  if (!heading) return heading.error();
  return Odometry{stamp.value(), {p.value(), heading.value()}};
}

agent::Result<std::vector<sim::Vec2>> parse_pose_array(const json& msg) {
  auto stamp = parse_header_stamp(msg);
  if (!stamp) return stamp.error();
  auto poses = field(msg, "", "poses");
  if (!poses) return poses.error();
  if (!poses.value()->is_array()) return Error{"poses", "expected an array"};
  std::vector<sim::Vec2> out;
  out.reserve(poses.value()->size());
  for (std::size_t i = 0; i < poses.value()->size(); ++i) {
    const std::string path = "poses[" + std::to_string(i) + "]";
    auto position = object((*poses.value())[i], path, "position");
    if (!position) return position.error();
    auto p = point(*position.value(), path + ".position");
    if (!p) return p.error();
    out.push_back(p.value());
  }
  return out;
}

agent::Result<double> parse_float32(const json& msg) { return number(msg, "", "data"); }

bool valid_field_path(std::string_view field) {
  if (field.empty() || field.size() > 256 || field.front() == '.' || field.back() == '.') return false;
  for (std::size_t i = 0; i < field.size(); ++i) {
    const char ch = field[i];
    if (ch == '.' ? field[i - 1] == '.' : !(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_')) return false;
  }
  return true;
}

agent::Result<double> parse_field_reading(const json& msg, std::string_view field) {
  const json* at = &msg;
  std::string path;
  for (std::size_t start = 0; start <= field.size();) {
    const auto dot = std::min(field.find('.', start), field.size());
    const std::string key(field.substr(start, dot - start));
    path = path.empty() ? key : path + "." + key;
    if (at->is_object() && at->contains(key)) {
      at = &(*at)[key];
    } else if (at->is_array() && !key.empty() && std::all_of(key.begin(), key.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)) != 0; }) && key.size() < 10 &&
               std::stoul(key) < at->size()) {
      at = &(*at)[std::stoul(key)];
    } else {
      return Error{path, "no such field"};
    }
    start = dot + 1;
  }
  if (at->is_boolean()) return at->get<bool>() ? 1.0 : 0.0;
  if (!at->is_number()) return Error{path, "expected a number or a boolean"};
  const double d = at->get<double>();
  if (!std::isfinite(d)) return Error{path, "must be finite"};
  return d;
}

agent::Result<sim::VelocityCommand> parse_twist(const json& msg) {
  auto linear = object(msg, "", "linear");
  if (!linear) return linear.error();
  auto angular = object(msg, "", "angular");
  if (!angular) return angular.error();
  auto v = number(*linear.value(), "linear", "x");
  if (!v) return v.error();
  auto w = number(*angular.value(), "angular", "z");
  if (!w) return w.error();
  return sim::VelocityCommand{v.value(), w.value()};
}

json stamp_json(Stamp stamp, StampStyle style) {
  if (style == StampStyle::ros1) return {{"secs", stamp.sec}, {"nsecs", stamp.nanosec}};
  return {{"sec", stamp.sec}, {"nanosec", stamp.nanosec}};
}

namespace {
json header(Stamp stamp, StampStyle style, std::uint32_t seq, const char* frame) {
  json h = {{"stamp", stamp_json(stamp, style)}, {"frame_id", frame}};
  if (style == StampStyle::ros1) h["seq"] = seq;  // ROS 2 headers have no seq
  return h;
}
json vec3(double x, double y, double z) { return {{"x", x}, {"y", y}, {"z", z}}; }
}  // namespace

json odometry_message(const sim::Pose& pose, const sim::VelocityCommand& twist, Stamp stamp, StampStyle style,
                      std::uint32_t seq) {
  const json zero36 = std::vector<double>(36, 0.0);
  return {{"header", header(stamp, style, seq, "odom")},
          {"child_frame_id", "base_link"},
          {"pose",
           {{"pose",
             {{"position", vec3(pose.position.x, pose.position.y, 0)},
              {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(pose.heading / 2)}, {"w", std::cos(pose.heading / 2)}}}}},
            {"covariance", zero36}}},
          {"twist", {{"twist", {{"linear", vec3(twist.linear, 0, 0)}, {"angular", vec3(0, 0, twist.angular)}}}, {"covariance", zero36}}}};
}

json pose_array_message(const std::vector<sim::Vec2>& positions, Stamp stamp, StampStyle style, std::uint32_t seq) {
  json poses = json::array();
  for (const auto& p : positions)
    poses.push_back({{"position", vec3(p.x, p.y, 0)}, {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}}}});
  return {{"header", header(stamp, style, seq, "odom")}, {"poses", std::move(poses)}};
}

json float32_message(double value) { return {{"data", value}}; }

json twist_message(const sim::VelocityCommand& command) {
  return {{"linear", vec3(command.linear, 0, 0)}, {"angular", vec3(0, 0, command.angular)}};
}

namespace {
void with_id(json& op, std::string_view id) {
  if (!id.empty()) op["id"] = id;
}
}  // namespace

json advertise_op(std::string_view topic, std::string_view type, std::string_view id) {
  json op = {{"op", "advertise"}, {"topic", topic}, {"type", type}};
  with_id(op, id);
  return op;
}

json unadvertise_op(std::string_view topic, std::string_view id) {
  json op = {{"op", "unadvertise"}, {"topic", topic}};
  with_id(op, id);
  return op;
}

json publish_op(std::string_view topic, json msg) { return {{"op", "publish"}, {"topic", topic}, {"msg", std::move(msg)}}; }

json subscribe_op(std::string_view topic, std::string_view type, int throttle_rate_ms, int queue_length,
                  std::string_view id) {
  json op = {{"op", "subscribe"}, {"topic", topic}, {"type", type}, {"throttle_rate", throttle_rate_ms},
             {"queue_length", queue_length}};
  with_id(op, id);
  return op;
}

json unsubscribe_op(std::string_view topic, std::string_view id) {
  json op = {{"op", "unsubscribe"}, {"topic", topic}};
  with_id(op, id);
  return op;
}

json call_service_op(std::string_view service, json args, std::string_view id) {
  json op = {{"op", "call_service"}, {"service", service}, {"args", std::move(args)}};
  with_id(op, id);
  return op;
}

json service_response_op(std::string_view service, std::string_view id, json values, bool result) {
  json op = {{"op", "service_response"}, {"service", service}, {"values", std::move(values)}, {"result", result}};
  with_id(op, id);
  return op;
}

json status_op(std::string_view level, std::string_view msg, std::string_view id) {
  json op = {{"op", "status"}, {"level", level}, {"msg", msg}};
  with_id(op, id);
  return op;
}

const char* to_string(GoalStatus s) {
  switch (s) {
    case GoalStatus::unknown: return "unknown";
    case GoalStatus::accepted: return "accepted";
    case GoalStatus::executing: return "executing";
    case GoalStatus::canceling: return "canceling";
    case GoalStatus::succeeded: return "succeeded";
    case GoalStatus::canceled: return "canceled";
    case GoalStatus::aborted: return "aborted";
  }
  return "unknown";
}

json send_action_goal_op(std::string_view action, std::string_view action_type, json args, std::string_view id,
                         bool feedback) {
  json op = {{"op", "send_action_goal"}, {"action", action}, {"action_type", action_type}, {"args", std::move(args)},
             {"feedback", feedback}};
  with_id(op, id);
  return op;
}

json cancel_action_goal_op(std::string_view action, std::string_view id) {
  json op = {{"op", "cancel_action_goal"}, {"action", action}};
  with_id(op, id);
  return op;
}

json action_feedback_op(std::string_view action, std::string_view id, json values) {
  json op = {{"op", "action_feedback"}, {"action", action}, {"values", std::move(values)}};
  with_id(op, id);
  return op;
}

json action_result_op(std::string_view action, std::string_view id, json values, GoalStatus status, bool result) {
  json op = {{"op", "action_result"}, {"action", action}, {"values", std::move(values)},
             {"status", static_cast<int>(status)}, {"result", result}};
  with_id(op, id);
  return op;
}

std::string actionlib_message_type(std::string_view action_type, std::string_view part) {
  std::string base = canonical_type(std::string(action_type));  // pkg/Name or pkg/NameAction
  const std::string_view suffix = "Action";
  if (base.size() < suffix.size() || base.compare(base.size() - suffix.size(), suffix.size(), suffix) != 0)
    base += suffix;
  return base + std::string(part);
}

GoalStatus from_actionlib_status(int code) {
  switch (code) {
    case 0:  // PENDING
    case 1: return GoalStatus::accepted;  // ACTIVE
    case 2:  // PREEMPTED
    case 8: return GoalStatus::canceled;  // RECALLED
    case 3: return GoalStatus::succeeded;
    case 4:  // ABORTED
    case 5:  // REJECTED
    case 9: return GoalStatus::aborted;  // LOST
    case 6:  // PREEMPTING
    case 7: return GoalStatus::canceling;  // RECALLING
    default: return GoalStatus::unknown;
  }
}

namespace {
// A zero stamp: actionlib's "now" for a goal, and "this id, whenever sent" for a cancel.
json zero_ros1_time() { return {{"secs", 0}, {"nsecs", 0}}; }
}  // namespace

json actionlib_goal_message(std::string_view id, json goal) {
  return {{"header", {{"seq", 0}, {"stamp", zero_ros1_time()}, {"frame_id", ""}}},
          {"goal_id", {{"stamp", zero_ros1_time()}, {"id", id}}},
          {"goal", std::move(goal)}};
}

json actionlib_cancel_message(std::string_view id) { return {{"stamp", zero_ros1_time()}, {"id", id}}; }

}  // namespace sanrl::robot_bridge
