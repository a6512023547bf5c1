# triton_nav: the navigation EKF (onboard autonomy, no I/O).
add_library(triton_nav STATIC src/ekf.cpp)
target_include_directories(triton_nav PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_nav PUBLIC triton_proto triton_geometry Eigen3::Eigen)
triton_strict(triton_nav)
triton_autonomy_target(triton_nav)

# bench-nav: EKF and panel-detector costs (run by ./triton bench). Reuses the
# seeded truth generator and frame renderer of the test-support library.
add_executable(bench-nav bench/bench_nav.cpp)
target_link_libraries(bench-nav PRIVATE triton_test_support triton_nav triton_perception)
triton_strict(bench-nav)
