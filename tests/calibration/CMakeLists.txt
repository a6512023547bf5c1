# Calibration: boards, intrinsics, the stereo pair, the files and the start-up check; on real
# photographs (opencv-doc) and on the simulated tank day's rendered boards.
triton_add_gtest(test_calibration LABELS unit SOURCES test_calibration.cpp
                 LIBS triton_calibration triton_autonomy triton_shared opencv_imgcodecs)
if(TARGET triton_sim)
  triton_add_gtest(test_calibration_sim LABELS unit SOURCES test_calibration_sim.cpp
                   LIBS triton_calibration triton_sim triton_shared opencv_imgcodecs)
  triton_add_gtest(test_calibrate_tool LABELS integration SOURCES test_calibrate_tool.cpp
                   LIBS triton_calibration triton_shared opencv_imgcodecs)
  add_dependencies(test_calibrate_tool triton-calibrate triton-sim-calibration-views)
endif()
