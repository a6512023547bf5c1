triton_add_gtest(test_arm LABELS unit SOURCES test_arm.cpp LIBS triton_arm triton_shared)

# Homing and visual servoing against the simulator's arm (tests may link the sim).
if(TARGET triton_sim)
  triton_add_gtest(test_arm_sim LABELS unit SOURCES test_arm_sim.cpp
                   LIBS triton_arm triton_perception triton_sim triton_shared)
endif()

# Design aid for the calibration poses (not a test): gripper-marker visibility per pose.
if(TARGET triton_sim)
  add_executable(arm-pose-survey arm_pose_survey.cpp)
  target_link_libraries(arm-pose-survey PRIVATE triton_test_support triton_perception triton_sim triton_shared
                                        opencv_imgcodecs)
  triton_strict(arm-pose-survey)
endif()
