# triton_sim: the simulator library (world, vehicle dynamics, sensors, cameras).
# Simulator code: autonomy targets must never link it (triton_sim_target).
add_library(triton_sim STATIC
  src/geometry.cpp
  src/dynamics.cpp
  src/sensors.cpp
  src/sensor_faults.cpp
  src/world.cpp
  src/camera.cpp
  src/simulator.cpp
  src/assets.cpp
  src/as_built.cpp
  src/calibration_views.cpp
  src/actuator_watchdog.cpp
)
target_include_directories(triton_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_sim PUBLIC triton_proto triton_shared triton_board triton_geometry Eigen3::Eigen
                                        opencv_core opencv_imgproc opencv_imgcodecs
                                        opencv_calib3d opencv_aruco)
target_include_directories(triton_sim SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
triton_strict(triton_sim)
triton_sim_target(triton_sim)
triton_domain(triton_sim sim)

# The simulated tank day's board images for triton-calibrate (docs/calibration.md).
add_executable(triton-sim-calibration-views tools/calibration_views.cpp)
target_link_libraries(triton-sim-calibration-views PRIVATE triton_sim CLI11::CLI11)
triton_strict(triton-sim-calibration-views)
triton_sim_target(triton-sim-calibration-views)

# Generates config/sim/panel_template.png (deterministic; committed with the PNG).
add_executable(triton-sim-make-template tools/make_panel_template.cpp)
target_link_libraries(triton-sim-make-template PRIVATE triton_sim)
triton_strict(triton-sim-make-template)
triton_domain(triton-sim-make-template sim)

add_executable(bench-sim bench/bench_sim.cpp)
target_link_libraries(bench-sim PRIVATE triton_sim)
target_compile_definitions(bench-sim PRIVATE TRITON_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
triton_strict(bench-sim)
triton_sim_target(bench-sim)
triton_domain(bench-sim sim)

# Renders a scenario's cameras to PNGs (docs, eyeballing).
add_executable(triton-sim-snapshot tools/snapshot.cpp)
target_link_libraries(triton-sim-snapshot PRIVATE triton_sim)
triton_strict(triton-sim-snapshot)
triton_domain(triton-sim-snapshot sim)

# The triton-sim process (node shell: sockets, pacing).
# The surface USBL head's USBLLONG TCP output (the gateway's USBL relay reads it).
add_library(triton_sim_usbllong STATIC apps/usbllong_server.cpp)
target_include_directories(triton_sim_usbllong PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/apps)
target_link_libraries(triton_sim_usbllong PUBLIC triton_proto triton_shared triton_acoustic)
triton_strict(triton_sim_usbllong)
triton_sim_target(triton_sim_usbllong)
triton_domain(triton_sim_usbllong sim)
add_executable(triton-sim apps/triton_sim.cpp)
target_link_libraries(triton-sim PRIVATE triton_sim triton_shared triton_sim_usbllong)
triton_strict(triton-sim)
triton_sim_target(triton-sim)
triton_domain(triton-sim sim)
