# triton_control: the cascade controller (pose PID -> twist PID + model feed-forward ->
# thruster allocation). Onboard autonomy: no I/O, never links the simulator.
add_library(triton_control STATIC
  src/allocation.cpp
  src/pid.cpp
  src/cascade.cpp
)
target_include_directories(triton_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_control PUBLIC triton_proto triton_shared triton_geometry Eigen3::Eigen)
triton_strict(triton_control)
triton_autonomy_target(triton_control)

# bench-control: controller update and allocation cost beside a bare Eigen baseline.
add_executable(bench-control bench/bench_control.cpp)
target_link_libraries(bench-control PRIVATE triton_control)
triton_strict(bench-control)
