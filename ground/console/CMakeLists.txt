# The Qt supervisor console: library triton_console (model, gateway
# connection, views) and the thin app triton-ground.
set(CMAKE_AUTOMOC ON)

add_library(triton_console STATIC
  include/triton/ground/console.hpp
  include/triton/ground/console_model.hpp
  include/triton/ground/gateway_connection.hpp
  include/triton/ground/views.hpp
  include/triton/ground/views/common.hpp
  include/triton/ground/views/time_plot.hpp
  include/triton/ground/views/mission_view.hpp
  include/triton/ground/views/panel_plane.hpp
  include/triton/ground/views/panel_view.hpp
  include/triton/ground/views/arm_plane.hpp
  include/triton/ground/views/arm_view.hpp
  include/triton/ground/views/camera_image.hpp
  include/triton/ground/views/camera_view.hpp
  include/triton/ground/views/links_view.hpp
  include/triton/ground/views/events_view.hpp
  include/triton/ground/main_window.hpp
  include/triton/ground/replay.hpp
  src/console_model.cpp
  src/gateway_connection.cpp
  src/views/view_util.hpp
  src/views/view_util.cpp
  src/views/common.cpp
  src/views/time_plot.cpp
  src/views/mission_view.cpp
  src/views/panel_plane.cpp
  src/views/panel_view.cpp
  src/views/arm_plane.cpp
  src/views/arm_view.cpp
  src/views/camera_image.cpp
  src/views/camera_view.cpp
  src/views/links_view.cpp
  src/views/events_view.cpp
  src/main_window.cpp
  src/replay.cpp
)
target_include_directories(triton_console PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_console PUBLIC triton_shared triton_mcap triton_geometry Qt5::Widgets Qt5::Charts
                                            Eigen3::Eigen)
triton_strict(triton_console)
triton_domain(triton_console ground)

add_executable(triton-ground apps/triton_ground.cpp)
target_link_libraries(triton-ground PRIVATE triton_console)
triton_strict(triton-ground)
triton_domain(triton-ground ground)

# Frame-to-screen latency, CPU and memory of the console (docs/console.md).
add_executable(bench-ground bench/bench_ground.cpp)
target_link_libraries(bench-ground PRIVATE triton_console)
triton_strict(bench-ground)
triton_domain(bench-ground ground)
