# bridge.roslibjs: sanrl-simbot against roslibjs (the npm package `roslib`, pinned with its whole
# dependency tree in package-lock.json), a rosbridge v2 client nobody here wrote. `npm ci` installs
# it into this directory of the build tree as part of ALL; the test drives a real simbot with it.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(SANRL_NODE_EXECUTABLE NAMES node nodejs DOC "Node.js, for the roslibjs test (tests/roslib)")
find_program(SANRL_NPM_EXECUTABLE NAMES npm DOC "npm, to install roslibjs for its test (tests/roslib)")

if(NOT SANRL_NODE_EXECUTABLE OR NOT SANRL_NPM_EXECUTABLE)
  # Not a silent skip: the test exists and fails, saying why.
  set(roslib_missing "node and npm are required for bridge.roslibjs (node: ${SANRL_NODE_EXECUTABLE}, npm: ${SANRL_NPM_EXECUTABLE}); docker/install-deps.sh installs them, then reconfigure")
  message(WARNING "${roslib_missing}")
  add_test(NAME bridge.roslibjs COMMAND ${CMAKE_COMMAND} -E echo "FAIL: ${roslib_missing}")
  set_tests_properties(bridge.roslibjs PROPERTIES FAIL_REGULAR_EXPRESSION "FAIL: " LABELS bridge)
  return()
endif()

include(${PROJECT_SOURCE_DIR}/cmake/npm.cmake)
sanrl_npm_ci(roslib_node_modules "roslibjs for bridge.roslibjs")

add_test(NAME bridge.roslibjs
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/run_roslib_test.py $<TARGET_FILE:sanrl-simbot>
                 ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(bridge.roslibjs PROPERTIES
  TIMEOUT 120
  LABELS bridge
  ENVIRONMENT "SANRL_NODE=${SANRL_NODE_EXECUTABLE}")

# The same against a symbolic world served as a robot: its conditions as topics, its modules as
# ROS 2 actions driven through ROSLIB.Action (roslib 2.x), ten times faster than real time.
add_test(NAME bridge.roslibjs_office
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/run_roslib_test.py $<TARGET_FILE:sanrl-simbot>
                 ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR} office --domain office --time-scale 10)
set_tests_properties(bridge.roslibjs_office PROPERTIES
  TIMEOUT 120
  LABELS bridge
  ENVIRONMENT "SANRL_NODE=${SANRL_NODE_EXECUTABLE}")
