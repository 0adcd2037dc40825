# sanrl::api — request routing and handlers as pure functions (request in, response out),
# the agent host that runs agents on a worker pool given to it, metrics, stream frames;
# openapi.yaml documents the contract.
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS url)
add_library(sanrl_api agent_host.cpp router.cpp metrics.cpp stream.cpp)
add_library(sanrl::api ALIAS sanrl_api)
target_link_libraries(sanrl_api
  PUBLIC sanrl::agent sanrl::sim sanrl::storage sanrl::robot_bridge
  PRIVATE Boost::url sanrl_options)
