# sanrl_bench: the cost of one spreading cycle and of one decision against the floor of a
# plain sparse matrix-vector product with as many nonzeros as the network has links.
find_package(benchmark REQUIRED)

add_executable(sanrl_bench spreading_bench.cpp)
target_link_libraries(sanrl_bench PRIVATE sanrl::agent benchmark::benchmark sanrl_options)

# sanrl_sim_bench: simulator throughput with the SAN-RL agent deciding (ticks/s, episodes/s).
add_executable(sanrl_sim_bench sim_bench.cpp)
target_link_libraries(sanrl_sim_bench PRIVATE sanrl::agent sanrl::sim benchmark::benchmark sanrl_options)

# sanrl_ws_load: many stream clients of one agent, frame latency (bench/load.sh runs it).
find_package(Threads REQUIRED)
add_executable(sanrl_ws_load ws_load.cpp)
target_link_libraries(sanrl_ws_load PRIVATE sanrl::asio nlohmann_json::nlohmann_json Threads::Threads sanrl_options)

# sanrl_bridge_latency: /odom in to /cmd_vel out through the robot bridge, p50/p99, CPU.
add_executable(sanrl_bridge_latency bridge_latency.cpp)
target_link_libraries(sanrl_bridge_latency PRIVATE sanrl::robot_bridge Threads::Threads sanrl_options)

# sanrl_bound_latency: a robot world binding a network, ten signals at 50 Hz: condition to
# decision, decision to goal, stop to cancel (p50, p99), and the bridge's CPU.
add_executable(sanrl_bound_latency bound_latency.cpp)
target_link_libraries(sanrl_bound_latency PRIVATE sanrl::robot_bridge Threads::Threads sanrl_options)
