triton_add_gtest(test_perception LABELS unit SOURCES test_panel_detector.cpp
                 LIBS triton_perception triton_shared opencv_imgcodecs)
target_compile_definitions(test_perception PRIVATE
  TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}" TRITON_BIN_DIR_FALLBACK="${CMAKE_BINARY_DIR}/bin")
add_dependencies(test_perception triton-detect)

# On the simulator's rendered frames (only when the simulator is in the build).
if(TARGET triton_sim)
  triton_add_gtest(test_perception_sim LABELS unit SOURCES test_detector_sim.cpp
                   LIBS triton_perception triton_sim triton_shared)
  target_compile_definitions(test_perception_sim PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
endif()

# Valve and marker detectors (issue 8) on the simulator's stereo frames.
if(TARGET triton_sim)
  triton_add_gtest(test_manip_perception_sim LABELS unit SOURCES test_manip_perception_sim.cpp
                   LIBS triton_perception triton_sim triton_shared opencv_imgcodecs)
  target_compile_definitions(test_manip_perception_sim PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_manip_perception_sim triton-detect)
endif()
if(TARGET triton_sim)
  add_executable(make-valve-training make_valve_training.cpp)
  target_link_libraries(make-valve-training PRIVATE triton_sim triton_shared opencv_imgcodecs)
  target_compile_definitions(make-valve-training PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
  triton_strict(make-valve-training)
endif()
