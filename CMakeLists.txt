cmake_minimum_required(VERSION 3.25)
project(sanrl VERSION 0.1.0 DESCRIPTION "Spreading activation networks with reinforcement learning"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SANRL_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(SANRL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SANRL_BUILD_TESTS "Build the test suites" ON)
option(SANRL_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SANRL_WEB "Build the browser dashboard (web/, needs Node.js and npm) into sanrld" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

include(cmake/options.cmake)
include(cmake/embed.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS program_options)
# Boost.Asio and Boost.Beast are compiled once, in sanrl::asio (common/asio.cpp), not inline in
# every file that includes them; set for every file so that no two of them disagree.
add_compile_definitions(BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION)

# Libraries first (one per folder, arrows one way: agent <- sim <- api <- server, sim <-
# experiments for the command line, and common/ beneath them all), then the thin executables
# that wire them.
add_subdirectory(common)
add_subdirectory(agent)
add_subdirectory(sim)
add_subdirectory(experiments)
add_subdirectory(storage)
add_subdirectory(robot_bridge)
add_subdirectory(api)
if(SANRL_WEB)
  add_subdirectory(web)  # sets SANRL_WEB_DIST_DIR, where the bundle is built
endif()
add_subdirectory(server)
add_subdirectory(cli)

# A fuzz build (SANRL_FUZZ) builds and runs the harnesses only; the other presets build
# the normal suite, which replays the harnesses' corpora (fuzz/CMakeLists.txt).
if(SANRL_BUILD_TESTS OR SANRL_FUZZ)
  enable_testing()
endif()
if(SANRL_BUILD_TESTS AND NOT SANRL_FUZZ)
  add_subdirectory(tests)
endif()
add_subdirectory(fuzz)
if(SANRL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
