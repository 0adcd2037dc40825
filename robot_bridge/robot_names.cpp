#include "robot_bridge/robot_names.hpp"

namespace sanrl::robot_bridge {
namespace {
bool letter(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
bool digit(char c) { return c >= '0' && c <= '9'; }
}  // namespace

std::string ros_name_problem(std::string_view name) {
  if (name.empty()) return "a ROS name component cannot be empty";
  if (digit(name.front())) return "a ROS name component cannot start with a digit";
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!letter(c) && !digit(c) && c != '_')
      return "a ROS name component has only letters, digits and '_'";
    if (c == '_' && i > 0 && name[i - 1] == '_') return "a ROS name component cannot have two '_' in a row";
  }
  return {};
}

bool valid_ros_name_component(std::string_view name) { return ros_name_problem(name).empty(); }

}  // namespace sanrl::robot_bridge
