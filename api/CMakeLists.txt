# sanrl::api — request routing as a pure function (request in, response out); the agent host
# that runs agents on a worker pool given to it (agent_host*.cpp), with the request bodies
# (requests), the kinds of world (worlds), the stream frames (frames, stream) and the values
# as stored and read (values); metrics. openapi.yaml documents the contract.
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS url)
add_library(sanrl_api
  agent_host.cpp
  agent_host_run.cpp
  agent_host_cluster.cpp
  requests.cpp
  worlds.cpp
  frames.cpp
  values.cpp
  router.cpp
  metrics.cpp
  stream.cpp)
add_library(sanrl::api ALIAS sanrl_api)
target_link_libraries(sanrl_api
  PUBLIC sanrl::agent sanrl::sim sanrl::storage
  PRIVATE Boost::url sanrl_options)
