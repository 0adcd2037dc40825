#include "robot_bridge/simbot.hpp"

int main(int argc, char** argv) { return sanrl::robot_bridge::run_simbot(argc, argv); }
