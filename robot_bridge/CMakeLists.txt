# sanrl::robot_bridge — the World of a physical robot over the rosbridge v2 protocol
# (a Beast WebSocket client), and sanrl-simbot, the simulator served as such a robot.
find_package(Threads REQUIRED)
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS url)
add_library(sanrl_robot_bridge
  rosbridge.cpp
  rosbridge_server.cpp
  robot_names.cpp
  robot_link.cpp
  robot_world.cpp
  bound_world.cpp)
add_library(sanrl::robot_bridge ALIAS sanrl_robot_bridge)
target_link_libraries(sanrl_robot_bridge
  PUBLIC sanrl::agent sanrl::sim sanrl::asio nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE Boost::url sanrl_options)

# sanrl::robot_kind — the robot as a kind of world for the daemon's agents (api/worlds); the
# daemon registers it, so that the API itself needs no robot.
add_library(sanrl_robot_kind robot_kind.cpp)
add_library(sanrl::robot_kind ALIAS sanrl_robot_kind)
target_link_libraries(sanrl_robot_kind PUBLIC sanrl::api PRIVATE sanrl::robot_bridge sanrl_options)

add_executable(sanrl-simbot simbot_main.cpp simbot.cpp)
target_link_libraries(sanrl-simbot PRIVATE sanrl::robot_bridge sanrl::common Boost::program_options sanrl_options)
