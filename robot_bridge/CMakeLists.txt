# sanrl::robot_bridge — filled by a later issue (see ARCHITECTURE.md); an INTERFACE target for now
# so the layout and the dependency arrows exist from the start.
add_library(sanrl_robot_bridge INTERFACE)
add_library(sanrl::robot_bridge ALIAS sanrl_robot_bridge)
