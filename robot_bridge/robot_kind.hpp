#pragma once
// The robot as a kind of world the daemon's agents can name ({"kind": "robot", "url": ...}):
// its documents are checked by parse_robot_world, an agent keeps a RobotLink open while it has
// the world, and a run drives the robot through a RobotWorld. The daemon registers it
// (server/daemon.cpp); the API itself knows no robot.
#include <memory>

#include "api/worlds.hpp"

namespace sanrl::robot_bridge {

[[nodiscard]] std::unique_ptr<api::WorldKind> robot_world_kind();

}  // namespace sanrl::robot_bridge
