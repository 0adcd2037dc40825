find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
include(GoogleTest)

add_library(sanrl_test_support STATIC support/process.cpp support/postgres.cpp)
target_link_libraries(sanrl_test_support PUBLIC sanrl::asio sanrl_options_public PRIVATE sanrl::storage sanrl_options)

# Engine suites against the agent library's public interface.
add_executable(agent_tests
  agent/selection_test.cpp
  agent/spreading_test.cpp
  agent/learner_test.cpp)
target_link_libraries(agent_tests PRIVATE sanrl::agent GTest::gtest_main sanrl_options)
gtest_discover_tests(agent_tests DISCOVERY_MODE PRE_TEST)

# The navigation world (sim/): mechanics, behaviours, reward, maps, calibration.
file(GLOB sim_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cpp)
if(sim_test_sources)
  add_executable(sim_tests ${sim_test_sources})
  target_link_libraries(sim_tests PRIVATE sanrl::sim GTest::gtest_main sanrl_options)
  target_compile_definitions(sim_tests PRIVATE SANRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(sim_tests DISCOVERY_MODE PRE_TEST)
endif()

# The experiments layer (experiments/): the fixed policies' measurement and calibration, the
# shared pieces (estimates, scoped priorities, the learning-curve runner) and the renderers.
file(GLOB experiments_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*_test.cpp)
add_executable(experiments_tests ${experiments_test_sources})
target_link_libraries(experiments_tests PRIVATE sanrl::experiments GTest::gtest_main sanrl_options)
# The checks that need an optimized build's speed (the statistical runs, a minute of load) skip
# themselves in the others. They are discovered apart and labelled `long`, so that the release
# preset runs them with the long checks and leaves the rest of the suite, which asan runs, alone.
set(experiments_optimized "Calibration.TheCriteriaHoldWithPairedConfidenceOver100000EpisodesPerPolicy")
gtest_discover_tests(experiments_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "-${experiments_optimized}")
gtest_discover_tests(experiments_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "${experiments_optimized}"
                     PROPERTIES LABELS long)

# A real PostgreSQL 15 for the tests that need one: started once before them and stopped
# after (CTest fixtures); its URI is in the file SANRL_TEST_POSTGRES_FILE names. Without
# PostgreSQL the start fails, and with it every test that needs the server.
set(SANRL_TEST_POSTGRES_FILE ${CMAKE_CURRENT_BINARY_DIR}/postgres.uri)
add_test(NAME postgres_start COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh start ${SANRL_TEST_POSTGRES_FILE})
add_test(NAME postgres_stop COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh stop ${SANRL_TEST_POSTGRES_FILE})
set_tests_properties(postgres_start PROPERTIES FIXTURES_SETUP postgres TIMEOUT 120)
set_tests_properties(postgres_stop PROPERTIES FIXTURES_CLEANUP postgres TIMEOUT 120)

# Storage on both backends: real SQLite files and databases on the real PostgreSQL.
add_executable(storage_tests storage/store_test.cpp)
target_link_libraries(storage_tests PRIVATE sanrl::storage sanrl_test_support GTest::gtest_main sanrl_options)
gtest_discover_tests(storage_tests DISCOVERY_MODE PRE_TEST PROPERTIES FIXTURES_REQUIRED postgres LABELS concurrency
                     ENVIRONMENT SANRL_TEST_POSTGRES_FILE=${SANRL_TEST_POSTGRES_FILE})

# The stream's fan-out in one process: the channel with the clock passed in, and the shared
# state under many threads (labelled, for the sanitizers that look for races and hangs).
add_executable(server_tests server/stream_channel_test.cpp server/shared_state_test.cpp)
target_link_libraries(server_tests PRIVATE sanrl::server GTest::gtest_main sanrl_options)
gtest_discover_tests(server_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 180 LABELS concurrency)

# The REST contract in one process: the router and the agent host over a temporary store,
# with a test executor and frame sink; no socket, no sanrld.
add_executable(router_tests api/router_test.cpp)
target_link_libraries(router_tests PRIVATE sanrl::api sanrl::robot_kind sanrl_test_support GTest::gtest_main sanrl_options)
gtest_discover_tests(router_tests DISCOVERY_MODE PRE_TEST PROPERTIES LABELS concurrency)

# A test run split over the workers: the same episodes for any split, cancel, priorities.
add_executable(split_run_tests api/split_run_test.cpp)
target_link_libraries(split_run_tests PRIVATE sanrl::api sanrl_test_support GTest::gtest_main sanrl_options)
gtest_discover_tests(split_run_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 300 LABELS concurrency)

# The daemon as a user meets it: a real sanrld over HTTP and WebSocket.
find_package(SQLite3 REQUIRED)
add_executable(api_tests api/daemon_test.cpp api/designer_test.cpp api/stream_test.cpp api/churn_test.cpp api/metrics_test.cpp support/daemon.cpp)
target_link_libraries(api_tests PRIVATE sanrl::agent sanrl::sim sanrl_test_support SQLite::SQLite3 Threads::Threads
                                        nlohmann_json::nlohmann_json GTest::gtest_main sanrl_options)
# promtool (Debian's prometheus package) lints /metrics; missing, the test fails and says so.
find_program(SANRL_PROMTOOL promtool)
if(NOT SANRL_PROMTOOL)
  set(SANRL_PROMTOOL /usr/bin/promtool)
endif()
target_compile_definitions(api_tests PRIVATE SANRLD="$<TARGET_FILE:sanrld>" $<$<CONFIG:Release>:SANRL_OPTIMIZED>
                                             SANRL_CLI="$<TARGET_FILE:sanrl>" SANRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             SANRL_PROMTOOL="${SANRL_PROMTOOL}")
add_dependencies(api_tests sanrld sanrl)
# The churn test drives the stream with the load tool (bench/ws_load.cpp), built with the benchmarks.
if(SANRL_BUILD_BENCHMARKS)
  target_compile_definitions(api_tests PRIVATE SANRL_WS_LOAD="$<TARGET_FILE:sanrl_ws_load>")
  add_dependencies(api_tests sanrl_ws_load)
endif()

# The robot bridge end to end: sanrld with sanrl-simbot, and with a robot the test plays.
add_executable(bridge_tests bridge/bridge_test.cpp bridge/rosbridge_test.cpp support/daemon.cpp)
target_link_libraries(bridge_tests PRIVATE sanrl::robot_bridge sanrl_test_support Threads::Threads
                                           nlohmann_json::nlohmann_json GTest::gtest_main sanrl_options)
target_compile_definitions(bridge_tests PRIVATE SANRLD="$<TARGET_FILE:sanrld>"
                                                SANRL_SIMBOT="$<TARGET_FILE:sanrl-simbot>")
add_dependencies(bridge_tests sanrld sanrl-simbot)
gtest_discover_tests(bridge_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 300 LABELS concurrency FIXTURES_REQUIRED postgres
                     ENVIRONMENT SANRL_TEST_POSTGRES_FILE=${SANRL_TEST_POSTGRES_FILE})
gtest_discover_tests(api_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "-Churn.*" PROPERTIES TIMEOUT 180 LABELS concurrency)
# Churn is a minute of load, in Release only (it skips itself elsewhere, the tsan preset too).
gtest_discover_tests(api_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "Churn.*" PROPERTIES TIMEOUT 180 LABELS long)

# sanrld on the real PostgreSQL (the fixture above): what it keeps across a kill, the same
# values as on SQLite, and its start-up errors.
add_executable(postgres_tests api/postgres_test.cpp support/daemon.cpp)
target_link_libraries(postgres_tests PRIVATE sanrl_test_support Threads::Threads nlohmann_json::nlohmann_json
                                             GTest::gtest_main sanrl_options)
target_compile_definitions(postgres_tests PRIVATE SANRLD="$<TARGET_FILE:sanrld>")
add_dependencies(postgres_tests sanrld)
gtest_discover_tests(postgres_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 180 FIXTURES_REQUIRED postgres LABELS concurrency
                     ENVIRONMENT SANRL_TEST_POSTGRES_FILE=${SANRL_TEST_POSTGRES_FILE})

# Several sanrld replicas on the real PostgreSQL: leases, messages between replicas, a killed
# replica's run moving, a stopping one's handed over (docs/cluster.md).
add_executable(cluster_tests api/cluster_test.cpp support/daemon.cpp)
target_link_libraries(cluster_tests PRIVATE sanrl_test_support Threads::Threads nlohmann_json::nlohmann_json
                                            GTest::gtest_main sanrl_options)
target_compile_definitions(cluster_tests PRIVATE SANRLD="$<TARGET_FILE:sanrld>")
add_dependencies(cluster_tests sanrld)
gtest_discover_tests(cluster_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED postgres
                     LABELS concurrency ENVIRONMENT SANRL_TEST_POSTGRES_FILE=${SANRL_TEST_POSTGRES_FILE})

# PostgreSQL restarted under two replicas in the middle of a run, on a server of its own: a
# long check, in the release preset only (SANRL_LONG_TESTS).
option(SANRL_LONG_TESTS "build and run the long checks (a PostgreSQL restart mid-run)" OFF)
if(SANRL_LONG_TESTS)
  add_executable(cluster_fault_tests api/cluster_fault_test.cpp support/daemon.cpp)
  target_link_libraries(cluster_fault_tests PRIVATE sanrl_test_support Threads::Threads nlohmann_json::nlohmann_json
                                                    GTest::gtest_main sanrl_options)
  target_compile_definitions(cluster_fault_tests PRIVATE SANRLD="$<TARGET_FILE:sanrld>"
                                                         SANRL_POSTGRES_SH="${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh")
  add_dependencies(cluster_fault_tests sanrld)
  gtest_discover_tests(cluster_fault_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 400 LABELS long)
endif()

# The command line as a user meets it: the real `sanrl` binary, its output and exit code.
add_executable(cli_tests
  cli/spread_test.cpp
  cli/validation_test.cpp
  cli/experiments_test.cpp)
target_link_libraries(cli_tests PRIVATE sanrl_test_support nlohmann_json::nlohmann_json GTest::gtest_main
                                        sanrl_options)
target_compile_definitions(cli_tests PRIVATE
  SANRL_CLI="$<TARGET_FILE:sanrl>"
  SANRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  $<$<CONFIG:Release>:SANRL_OPTIMIZED>)
add_dependencies(cli_tests sanrl)
set(cli_optimized "Reproduce.ThePapersClaimsHoldOnTheDefaultRun:Reproduce.TheSweepComparesTheLearnersOnTheDefaultRun:\
ReproduceStudy.TheSoundQLearningBaselineSettlesOnThePaperMap:ReproduceStudy.TheConsistentLearnerChoosesByTheRewardOnJobsAndAmbush:\
ReproduceOffice.SanRlLearnsFasterThanQLearningOnTheDefaultRun")
gtest_discover_tests(cli_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "-${cli_optimized}")
gtest_discover_tests(cli_tests DISCOVERY_MODE PRE_TEST TEST_FILTER "${cli_optimized}" PROPERTIES LABELS long)

# api/openapi.yaml: every path, method, status, $ref and example of the contract.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME api.openapi COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/api/openapi_check.py
                                  ${PROJECT_SOURCE_DIR}/api/openapi.yaml)

# Smoke tests of the real binaries.
add_test(NAME sanrl.help COMMAND sanrl --help)
add_test(NAME sanrl.version COMMAND sanrl --version)
set_tests_properties(sanrl.version PROPERTIES PASS_REGULAR_EXPRESSION "^sanrl ${PROJECT_VERSION}")
add_test(NAME sanrl.no_arguments COMMAND sanrl)
set_tests_properties(sanrl.no_arguments PROPERTIES WILL_FAIL TRUE)
add_test(NAME simbot.help COMMAND sanrl-simbot --help)
add_test(NAME simbot.bad_map COMMAND sanrl-simbot --map nowhere)
set_tests_properties(simbot.bad_map PROPERTIES WILL_FAIL TRUE)
add_test(NAME simbot.bad_address COMMAND sanrl-simbot --address 1.2.3.4.5 --port 0)
set_tests_properties(simbot.bad_address PROPERTIES PASS_REGULAR_EXPRESSION "sanrl-simbot: --address: invalid address")
# NaN passed a range check written `x < 0 || x > max`; a bare word was dropped.
add_test(NAME simbot.nan_rate COMMAND sanrl-simbot --port 0 --rate nan)
set_tests_properties(simbot.nan_rate PROPERTIES PASS_REGULAR_EXPRESSION "sanrl-simbot: --rate: must be between 0 and 1000")
add_test(NAME simbot.nan_cmd_timeout COMMAND sanrl-simbot --port 0 --cmd-timeout nan)
set_tests_properties(simbot.nan_cmd_timeout PROPERTIES PASS_REGULAR_EXPRESSION "sanrl-simbot: --cmd-timeout: must be between 0 and 3600")
add_test(NAME simbot.bare_word COMMAND sanrl-simbot --port 0 paper)
set_tests_properties(simbot.bare_word PROPERTIES PASS_REGULAR_EXPRESSION "sanrl-simbot: unexpected argument \"paper\"")
# A symbolic world served as a robot (--domain, --world with --network): its flags, and names that
# cannot be ROS names refused before anything is served.
foreach(case
    "unknown_domain|--domain;nowhere|--domain: unknown domain \"nowhere\" \\(built in: "
    "world_without_network|--world;${PROJECT_SOURCE_DIR}/examples/worlds/office.json|--world: needs --network"
    "network_without_world|--domain;office;--network;office|--network: only with --world"
    "domain_and_world|--domain;office;--world;w.json;--network;office|--world: cannot be combined with --domain"
    "domain_and_map|--domain;office;--map;paper|--domain: cannot be combined with --map"
    "time_scale_range|--domain;office;--time-scale;0|--time-scale: must be between 0.01 and 1000"
    "time_scale_nan|--domain;office;--time-scale;nan|--time-scale: must be between 0.01 and 1000"
    "time_scale_map|--time-scale;2|--time-scale: only with --domain or --world"
    "rate_symbolic|--domain;office;--rate;5|--rate: only with --map"
    "missing_world|--world;nowhere.json;--network;office|--world: cannot read \"nowhere.json\""
    "world_of_another_network|--world;${PROJECT_SOURCE_DIR}/examples/worlds/office.json;--network;navigation|--world: .*office.json: "
    "not_a_ros_name|--world;${CMAKE_CURRENT_BINARY_DIR}/dashed_world.json;--network;${CMAKE_CURRENT_BINARY_DIR}/dashed_network.json|--network: condition \"At-Desk\" cannot be served as a ROS name: a ROS name component has only letters, digits and '_'")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(LENGTH parts n)
  math(EXPR last "${n} - 1")
  list(GET parts ${last} expected)
  list(SUBLIST parts 1 -1 args)
  list(REMOVE_AT args -1)
  string(REPLACE ";" "|" args "${args}")
  string(REPLACE "|" ";" args "${args}")
  add_test(NAME simbot.${name} COMMAND sanrl-simbot --port 0 ${args})
  set_tests_properties(simbot.${name} PROPERTIES PASS_REGULAR_EXPRESSION "sanrl-simbot: ${expected}")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/dashed_network.json [=[{"name": "dashed", "conditions": ["At-Desk"],
  "modules": [{"name": "Sit", "pre": [], "add": ["At-Desk"]}], "goals": [{"name": "sit", "literal": "At-Desk"}]}]=])
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/dashed_world.json [=[{"kind": "symbolic", "name": "dashed", "tick": 0.5, "horizon": 10}]=])
# A world file is served (and then stopped by timeout).
add_test(NAME simbot.world_file COMMAND timeout 2 $<TARGET_FILE:sanrl-simbot> --port 0
         --world ${PROJECT_SOURCE_DIR}/examples/worlds/office.json --network office --time-scale 4)
set_tests_properties(simbot.world_file PROPERTIES PASS_REGULAR_EXPRESSION
  "serving world \"[^\"]*office.json\" as a rosbridge v2 robot on ws://127.0.0.1:[0-9]+")

# Protocol fidelity: roslibjs (a rosbridge client nobody here wrote) against sanrl-simbot.
add_subdirectory(roslib)

# The dashboard in a real browser: Debian's Chromium driven by playwright-core.
add_subdirectory(web)

# The cluster's deployment files (docker/compose.cluster.yaml, docker/nginx.cluster.conf,
# deploy/kubernetes/) against the real `sanrld --help` and api/openapi.yaml: YAML, flags, ports,
# health paths, Secret keys, and `nginx -t` when nginx is installed. Needs PyYAML (python3-yaml).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME deploy.manifests
         COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_manifests.py
                 $<TARGET_FILE:sanrld> ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.manifests PROPERTIES TIMEOUT 60 LABELS deploy)

# The stream relay between two stream endpoints in one process (an owner and a follower, each
# a sink and a WebSocket server), with real clients of the follower's stream.
add_executable(stream_relay_tests server/stream_relay_test.cpp)
target_link_libraries(stream_relay_tests PRIVATE sanrl::server nlohmann_json::nlohmann_json GTest::gtest_main sanrl_options)
gtest_discover_tests(stream_relay_tests DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 120 LABELS concurrency)

# The soak (bench/soak.sh, issue 17): 3 minutes of mixed REST load at about 1,000/s, 100 stream
# clients, stalled clients and a max-pace training run on a real sanrld, once on SQLite and once
# on the PostgreSQL fixture's server (a database of its own). It asserts the bounds (RSS growth
# from the warm-up (the first minute) to the end under 8 %, floors of a minute each (a floor wanders
# by about 5 % without a leak, bench/soak.sh; the 10-minute soak by hand keeps 5 %), no request error, each stalled client closed within 1.25
# times the stream timeout, /v1/health, SIGTERM exits 0, the stored episodes those
# acknowledged, integrity_check), never the req/s. Long: the release preset only; serial, so
# that it has the machine's cores to itself.
if(SANRL_LONG_TESTS AND SANRL_BUILD_BENCHMARKS)
  add_test(NAME soak.sqlite
           COMMAND bash ${PROJECT_SOURCE_DIR}/bench/soak.sh 3 --rss-bound 8 --sanrld $<TARGET_FILE:sanrld>
                   --ws-load $<TARGET_FILE:sanrl_ws_load>)
  add_test(NAME soak.postgres
           COMMAND bash ${PROJECT_SOURCE_DIR}/bench/soak.sh 3 --rss-bound 8 --db postgres --pg-uri-file ${SANRL_TEST_POSTGRES_FILE}
                   --sanrld $<TARGET_FILE:sanrld> --ws-load $<TARGET_FILE:sanrl_ws_load>)
  set_tests_properties(soak.sqlite soak.postgres PROPERTIES TIMEOUT 420 LABELS long RUN_SERIAL TRUE)
  set_tests_properties(soak.postgres PROPERTIES FIXTURES_REQUIRED postgres)
endif()
