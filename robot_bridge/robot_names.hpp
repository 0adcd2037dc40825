#pragma once
// How a symbolic world served as a robot (sanrl-simbot --domain, --world) names what it
// offers, so that any client can find it, and so that a robot world {"domain": ...} binds to it
// without bindings written out:
// - condition C is the topic /sanrl/conditions/C (std_msgs/Bool);
// - quantity Q (a number the world keeps, which sensed conditions read) is /sanrl/quantities/Q
//   (std_msgs/Float64);
// - module M is the action /sanrl/modules/M (sanrl_msgs/action/RunModule, an empty goal; the
//   result {success, message}, the feedback {elapsed}: s of the module's run);
// - /sanrl/reset (a service, args {} or {"seed": N}) starts a new episode, and /clock
//   (rosgraph_msgs/Clock) is the world's time, which --time-scale runs faster than real time.
#include <string>
#include <string_view>

namespace sanrl::robot_bridge {

inline constexpr std::string_view k_run_module_type = "sanrl_msgs/action/RunModule";
inline constexpr std::string_view k_bool_type = "std_msgs/Bool";
inline constexpr std::string_view k_float64_type = "std_msgs/Float64";
inline constexpr std::string_view k_clock_type = "rosgraph_msgs/Clock";

inline std::string condition_topic(std::string_view condition) { return "/sanrl/conditions/" + std::string(condition); }
inline std::string quantity_topic(std::string_view quantity) { return "/sanrl/quantities/" + std::string(quantity); }
inline std::string module_action(std::string_view module) { return "/sanrl/modules/" + std::string(module); }

// A valid component of a ROS name, by ROS 2's rules (stricter than ROS 1's): letters, digits
// and underscores, not starting with a digit, no two underscores in a row.
bool valid_ros_name_component(std::string_view name);
// Why a name is not one, for an error message (empty when it is).
std::string ros_name_problem(std::string_view name);

}  // namespace sanrl::robot_bridge
