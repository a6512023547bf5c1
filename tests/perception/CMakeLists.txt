triton_add_gtest(test_perception LABELS unit SOURCES test_panel_detector.cpp
                 LIBS triton_perception triton_shared opencv_imgcodecs)
add_dependencies(test_perception triton-detect)

# On the simulator's rendered frames (only when the simulator is in the build).
if(TARGET triton_sim)
  triton_add_gtest(test_perception_sim LABELS unit SOURCES test_detector_sim.cpp
                   LIBS triton_perception triton_sim triton_shared)
endif()

# Valve and marker detectors on the simulator's stereo frames.
if(TARGET triton_sim)
  triton_add_gtest(test_manip_perception_sim LABELS unit SOURCES test_manip_perception_sim.cpp
                   LIBS triton_perception triton_sim triton_shared opencv_imgcodecs)
  add_dependencies(test_manip_perception_sim triton-detect)
endif()
if(TARGET triton_sim)
  add_executable(make-valve-training make_valve_training.cpp)
  target_link_libraries(make-valve-training PRIVATE triton_test_support triton_sim triton_shared
                                            opencv_imgcodecs)
  triton_strict(make-valve-training)
endif()
