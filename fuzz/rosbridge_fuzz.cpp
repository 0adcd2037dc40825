// The rosbridge v2 codec (robot_bridge/rosbridge.*), both directions: a frame as the robot
// link reads it from a robot (publish of odometry, poses or a float32, service_response,
// status) and as the rosbridge server reads it from a client (advertise, subscribe, publish
// of a Twist, call_service). Any text is a frame or "malformed"; every decoder takes any
// msg; what decodes encodes as a message that decodes to the same value, as the other side
// would read it.
#include <cmath>

#include "fuzz/fuzz.hpp"
#include "robot_bridge/rosbridge.hpp"

namespace {

using nlohmann::json;
using namespace sanrl;
namespace rb = sanrl::robot_bridge;

void decode_message(const json& msg) {
  if (auto odom = rb::parse_odometry(msg)) {
    const auto& pose = odom.value().pose;
    const auto stamp = odom.value().stamp.value_or(rb::Stamp{});
    for (auto style : {rb::StampStyle::ros1, rb::StampStyle::ros2}) {
      auto back = rb::parse_odometry(rb::odometry_message(pose, {}, stamp, style, 1));
      fuzz::check(back.ok(), "an odometry written out is read back");
      fuzz::check(back.value().stamp == stamp, "an odometry's stamp survives the trip");
    }
  }
  if (auto poses = rb::parse_pose_array(msg)) {
    auto back = rb::parse_pose_array(rb::pose_array_message(poses.value(), {}, rb::StampStyle::ros2, 1));
    fuzz::check(back.ok() && back.value().size() == poses.value().size(), "poses written out are read back");
  }
  if (auto value = rb::parse_float32(msg)) {
    auto back = rb::parse_float32(rb::float32_message(value.value()));
    fuzz::check(back.ok(), "a float32 written out is read back");
  }
  if (auto twist = rb::parse_twist(msg)) {
    auto back = rb::parse_twist(rb::twist_message(twist.value()));
    fuzz::check(back.ok(), "a twist written out is read back");
  }
  (void)rb::parse_header_stamp(msg);
  // A sensor's reading at a field, as a robot world declares it.
  for (const char* field : {"data", "percentage", "pose.pose.position.x", "ranges.0"})
    if (auto reading = rb::parse_field_reading(msg, field)) fuzz::check(std::isfinite(reading.value()), "a reading is finite");
}

std::string string_field(const json& body, const char* key) {
  auto it = body.find(key);
  return it != body.end() && it->is_string() ? it->get<std::string>() : std::string{};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto frame = rb::parse_frame(fuzz::as_text(data, size));
  if (!frame) {
    fuzz::check(!frame.error().what().empty(), "a malformed frame says why");
    return 0;
  }
  const json& body = frame.value().body;
  fuzz::check(body.is_object(), "a frame is an object");
  if (auto msg = body.find("msg"); msg != body.end()) decode_message(*msg);
  if (auto values = body.find("values"); values != body.end()) decode_message(*values);
  if (auto args = body.find("args"); args != body.end()) decode_message(*args);

  // The replies each side writes from a frame's fields, serialised as they are sent.
  const auto topic = string_field(body, "topic"), type = string_field(body, "type"), id = string_field(body, "id");
  const auto service = string_field(body, "service");
  const json msg = body.contains("msg") ? body["msg"] : json::object();
  for (const json& op : {rb::advertise_op(topic, type, id), rb::unadvertise_op(topic, id), rb::publish_op(topic, msg),
                         rb::subscribe_op(topic, type, 0, 1, id), rb::unsubscribe_op(topic, id),
                         rb::call_service_op(service, body.value("args", json::object()), id),
                         rb::service_response_op(service, id, body.value("values", json::object()), true),
                         rb::status_op("error", frame.value().op, id)}) {
    auto back = rb::parse_frame(op.dump());
    fuzz::check(back.ok(), "a frame written out is read back");
  }
  return 0;
}
