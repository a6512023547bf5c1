triton_add_gtest(test_arm LABELS unit SOURCES test_arm.cpp LIBS triton_arm triton_shared)
target_compile_definitions(test_arm PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")

# Homing and visual servoing against the simulator's arm (tests may link the sim).
if(TARGET triton_sim)
  triton_add_gtest(test_arm_sim LABELS unit SOURCES test_arm_sim.cpp
                   LIBS triton_arm triton_perception triton_sim triton_shared)
  target_compile_definitions(test_arm_sim PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
endif()

# Design aid for the calibration poses (not a test): gripper-marker visibility per pose.
if(TARGET triton_sim)
  add_executable(arm-pose-survey arm_pose_survey.cpp)
  target_link_libraries(arm-pose-survey PRIVATE triton_perception triton_sim triton_shared opencv_imgcodecs)
  target_compile_definitions(arm-pose-survey PRIVATE TRITON_SOURCE_DIR_FALLBACK="${PROJECT_SOURCE_DIR}")
  triton_strict(arm-pose-survey)
endif()
