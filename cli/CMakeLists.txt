# The `sanrl` command line: offline use of the libraries (spread, and later evaluate and
# reproduce). main.cpp only hands argv to cli::run.
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/cli/version.hpp @ONLY)

add_library(sanrl_cli commands.cpp)
add_library(sanrl::cli ALIAS sanrl_cli)
target_include_directories(sanrl_cli PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(sanrl_cli PUBLIC sanrl::agent sanrl::sim PRIVATE sanrl::experiments Boost::program_options sanrl_options)

add_executable(sanrl main.cpp)
target_link_libraries(sanrl PRIVATE sanrl::cli sanrl_options)
