# sanrl_bench: the cost of one spreading cycle and of one decision against the floor of a
# plain sparse matrix-vector product with as many nonzeros as the network has links.
find_package(benchmark REQUIRED)

add_executable(sanrl_bench spreading_bench.cpp)
target_link_libraries(sanrl_bench PRIVATE sanrl::agent benchmark::benchmark sanrl_options)
