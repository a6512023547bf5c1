# Tools: benchmarks (bench-*, run by ./triton bench) and the demo driver.
add_executable(bench-msg bench/bench_msg.cpp)
target_link_libraries(bench-msg PRIVATE triton_shared)
triton_strict(bench-msg)
add_dependencies(bench-msg triton-vehicle triton-gateway)

add_subdirectory(keygen)

add_executable(triton-demo demo/triton_demo.cpp)
# The demo is a surface-side supervisor: it reads the scenario (for the tank start the
# operators know) and the simulator's ground truth for scoring; it runs no autonomy code.
target_link_libraries(triton-demo PRIVATE triton_sim triton_shared)
triton_strict(triton-demo)
add_dependencies(triton-demo triton-sim triton-vehicle triton-gateway triton-ctl)

# triton-campaign: docking trials in lock-step in-process (needs the simulator library).
if(TARGET triton_sim AND TARGET triton_autonomy)
  add_subdirectory(campaign)
endif()
