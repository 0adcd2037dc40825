# sanrl::experiments — the experiments of `sanrl reproduce` and `sanrl evaluate`, on top of
# the worlds of sim/: the shared pieces (learning-curve runner, scoped priorities, the one
# estimate type, paired differences), each experiment returning a typed result (the paper's
# navigation experiments, the office, the study of every learner over the domains), and the
# renderers (render/: JSON, Markdown, CSV, SVG) that draw them. No I/O, no HTTP.
add_library(sanrl_experiments
  evaluate.cpp
  learning_curve.cpp
  navigation.cpp
  office.cpp
  study.cpp
  continuous.cpp
  reproduce.cpp
  render/json.cpp
  render/continuous.cpp
  render/markdown.cpp
  render/csv.cpp
  render/figures.cpp
  render/svg.cpp)
add_library(sanrl::experiments ALIAS sanrl_experiments)
target_link_libraries(sanrl_experiments
  PUBLIC sanrl::sim sanrl::agent
  PRIVATE sanrl_options)
