# sanrl::sim — the worlds: the navigation world of the paper (§4) with its maps and their
# validation, the behaviour controllers, the two fixed policies of Figure 5, the symbolic
# worlds (office, jobs), and the built-in maps, networks and domains. No I/O, no HTTP. The
# experiments run on them live in experiments/.
add_library(sanrl_sim
  map.cpp
  builtin.cpp
  controllers.cpp
  navigation_world.cpp
  policy_lanes.cpp
  symbolic_world.cpp
  policies.cpp)
add_library(sanrl::sim ALIAS sanrl_sim)
target_link_libraries(sanrl_sim
  PUBLIC sanrl::agent
  PRIVATE sanrl_options)
# The world step takes square roots of sums of squares, never of a negative: no errno to set,
# so sqrt is the one instruction, not a branch around a libm call.
target_compile_options(sanrl_sim PRIVATE -fno-math-errno)

# The built-ins are these files of examples/, generated into examples.cpp (sim/examples.hpp)
# and regenerated when one changes; builtin.cpp says what each is.
set(example_files)
foreach(name maps/paper.json maps/fig6.json maps/ambush.json maps/lookout.json
             networks/navigation.json networks/navigation-continuous.json networks/office.json networks/jobs.json
             worlds/office.json worlds/jobs.json)
  list(APPEND example_files ${name} ${PROJECT_SOURCE_DIR}/examples/${name})
endforeach()
sanrl_embed(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/examples.cpp
  HEADER sim/examples.hpp
  NAMESPACE sanrl::sim::examples
  COMMENT "The built-in maps, networks and worlds from examples/"
  FILES ${example_files})
target_sources(sanrl_sim PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/examples.cpp)
# load_map's UsageError.
target_link_libraries(sanrl_sim PUBLIC sanrl::common)
