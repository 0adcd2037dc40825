# sanrl::sim — the navigation world of the paper (§4): maps and their validation, the
# behaviour controllers, the world itself, the built-in maps and network, the two fixed
# policies of Figure 5 and their evaluation, and the paper's experiments (`reproduce`) with
# their figures as SVG text. No I/O, no HTTP.
add_library(sanrl_sim
  map.cpp
  builtin.cpp
  controllers.cpp
  navigation_world.cpp
  symbolic_world.cpp
  policies.cpp
  evaluate.cpp
  svg.cpp
  reproduce.cpp
  reproduce_office.cpp
  study.cpp)
add_library(sanrl::sim ALIAS sanrl_sim)
target_link_libraries(sanrl_sim
  PUBLIC sanrl::agent
  PRIVATE sanrl_options)
