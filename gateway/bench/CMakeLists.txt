# bench-link: acoustic latency (simulated) and tether throughput through the gateway.
add_executable(bench-link bench_link.cpp)
target_link_libraries(bench-link PRIVATE triton_gateway triton_link triton_shared)
triton_strict(bench-link)
add_dependencies(bench-link triton-gateway)
