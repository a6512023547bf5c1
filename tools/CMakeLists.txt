# Tools: benchmarks (bench-*, run by ./triton bench) and the demo driver.
add_executable(bench-msg bench/bench_msg.cpp)
target_link_libraries(bench-msg PRIVATE triton_shared)
triton_strict(bench-msg)
add_dependencies(bench-msg triton-vehicle triton-gateway)

# bench-link: acoustic latency (simulated, both link ends) and tether throughput through the
# gateway.
add_executable(bench-link bench/bench_link.cpp)
target_link_libraries(bench-link PRIVATE triton_gateway triton_link triton_shared)
triton_strict(bench-link)
add_dependencies(bench-link triton-gateway)

add_subdirectory(keygen)

add_executable(triton-demo demo/triton_demo.cpp)
# The demo is a surface-side supervisor: it reads the scenario (for the tank start the
# operators know) and the simulator's ground truth for scoring, with the campaign's scoring
# of the arm's waypoints (triton_campaign); it runs no autonomy in-process.
target_link_libraries(triton-demo PRIVATE triton_campaign triton_sim triton_shared)
triton_strict(triton-demo)
triton_sim_target(triton-demo)
add_dependencies(triton-demo triton-sim triton-vehicle triton-gateway triton-ctl triton-keygen
                 triton-modem-emu)
if(TARGET triton-ground)
  add_dependencies(triton-demo triton-ground)
endif()

# triton-campaign: docking trials in lock-step in-process (needs the simulator library).
if(TARGET triton_sim AND TARGET triton_autonomy)
  add_subdirectory(campaign)
endif()

# bench-docking: real-time factor of a docking trial (in-process and through the processes),
# peak RSS and CPU per process.
if(TARGET triton_campaign)
  add_executable(bench-docking bench/bench_docking.cpp)
  target_link_libraries(bench-docking PRIVATE triton_campaign triton_shared)
  target_compile_definitions(bench-docking PRIVATE
    TRITON_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}" TRITON_BIN_DIR_DEFAULT="${CMAKE_BINARY_DIR}/bin")
  triton_strict(bench-docking)
  triton_sim_target(bench-docking)
  add_dependencies(bench-docking triton-demo)
endif()
