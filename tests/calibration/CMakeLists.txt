# Calibration: boards, intrinsics, the stereo pair, the files and the start-up check; on real
# photographs (opencv-doc) and on the simulated tank day's rendered boards.
triton_add_gtest(test_calibration LABELS unit SOURCES test_calibration.cpp
                 LIBS triton_calibration triton_autonomy triton_shared opencv_imgcodecs)
triton_add_gtest(test_dynamics LABELS unit SOURCES test_dynamics.cpp
                 LIBS triton_calibration triton_autonomy triton_shared)
triton_add_gtest(test_hand_eye LABELS unit SOURCES test_hand_eye.cpp
                 LIBS triton_calibration triton_shared)
triton_add_gtest(test_heading LABELS unit SOURCES test_heading.cpp
                 LIBS triton_calibration triton_nav triton_shared)
if(TARGET triton_campaign)
  triton_add_gtest(test_dynamics_sim LABELS unit SOURCES test_dynamics_sim.cpp
                   LIBS triton_campaign triton_calibration triton_shared)
  triton_add_gtest(test_hand_eye_sim LABELS integration SOURCES test_hand_eye_sim.cpp
                   LIBS triton_campaign triton_calibration triton_shared)
  triton_add_gtest(test_heading_sim LABELS integration SOURCES test_heading_sim.cpp
                   LIBS triton_campaign triton_calibration triton_shared)
endif()
if(TARGET triton_sim)
  triton_add_gtest(test_calibration_sim LABELS unit SOURCES test_calibration_sim.cpp
                   LIBS triton_calibration triton_sim triton_shared opencv_imgcodecs)
  triton_add_gtest(test_calibrate_tool LABELS integration SOURCES test_calibrate_tool.cpp
                   LIBS triton_calibration triton_mcap triton_shared opencv_imgcodecs)
  add_dependencies(test_calibrate_tool triton-calibrate triton-sim-calibration-views)
  if(TARGET triton-sim-dynamics-run)
    add_dependencies(test_calibrate_tool triton-sim-dynamics-run triton-sim-hand-eye-run)
  endif()
  if(TARGET triton-sim-heading-run)
    triton_add_gtest(test_heading_tool LABELS integration SOURCES test_heading_tool.cpp
                     LIBS triton_calibration triton_autonomy triton_mcap triton_shared)
    add_dependencies(test_heading_tool triton-calibrate triton-sim-heading-run)
  endif()
endif()
