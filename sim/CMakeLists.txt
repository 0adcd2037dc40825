# sanrl::sim — the worlds: the navigation world of the paper (§4) with its maps and their
# validation, the behaviour controllers, the two fixed policies of Figure 5, the symbolic
# worlds (office, jobs), and the built-in maps, networks and domains. No I/O, no HTTP. The
# experiments run on them live in experiments/.
add_library(sanrl_sim
  map.cpp
  builtin.cpp
  controllers.cpp
  navigation_world.cpp
  symbolic_world.cpp
  policies.cpp)
add_library(sanrl::sim ALIAS sanrl_sim)
target_link_libraries(sanrl_sim
  PUBLIC sanrl::agent
  PRIVATE sanrl_options)
