#pragma once
// sanrl-simbot: the navigation world served in real time as a robot behind rosbridge, so
// the bridge is tested end to end without hardware. main() is run_simbot.
namespace sanrl::robot_bridge {

int run_simbot(int argc, char** argv);

}  // namespace sanrl::robot_bridge
