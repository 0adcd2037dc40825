# sanrl::agent — the network, spreading activation, action selection, the learners and the
# World interface. No I/O, no HTTP.
add_library(sanrl_agent
  json_document.cpp
  network.cpp
  spreading.cpp
  spread_trace.cpp
  policy.cpp
  learner.cpp
  linear_values.cpp
  world.cpp
  episode.cpp)
add_library(sanrl::agent ALIAS sanrl_agent)
target_link_libraries(sanrl_agent
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json sanrl_options_public
  PRIVATE sanrl_options)
