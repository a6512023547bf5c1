# triton_shared: the project's common code (messaging, config, clock, liveness).
add_library(triton_shared STATIC
  src/clock.cpp
  src/command.cpp
  src/command_ledger.cpp
  src/connections.cpp
  src/config.cpp
  src/failsafe_action.cpp
  src/ledger_file.cpp
  src/curve.cpp
  src/liveness.cpp
  src/loop.cpp
  src/node.cpp
  src/process.cpp
  src/pubsub.cpp
  src/shutdown.cpp
  src/state_file.cpp
  src/tcp.cpp
)
target_include_directories(triton_shared PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_shared PUBLIC triton_proto PkgConfig::ZMQ Threads::Threads)
triton_strict(triton_shared)
# triton_geometry: angles and rotations, header-only.
add_subdirectory(geometry)
add_subdirectory(mcap)
# triton_acoustic: the acoustic link's wire format and components, used by both ends.
add_subdirectory(acoustic)
# triton_board: calibration boards, for the calibration tools and the simulator.
add_subdirectory(board)
