# The `sanrl` command line: offline use of the libraries (spread, evaluate and reproduce).
# main.cpp only hands argv to cli::run.
add_library(sanrl_cli commands.cpp)
add_library(sanrl::cli ALIAS sanrl_cli)
target_link_libraries(sanrl_cli PUBLIC sanrl::common sanrl::agent sanrl::sim
  PRIVATE sanrl::experiments Boost::program_options sanrl_options)

add_executable(sanrl main.cpp)
target_link_libraries(sanrl PRIVATE sanrl::cli sanrl_options)
