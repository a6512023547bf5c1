# triton_calibration: camera intrinsics and the stereo pair from board views (no I/O in the
# components; calibration_files.cpp is the node-side file helper), and the triton-calibrate tool.
add_library(triton_calibration STATIC src/camera_calibration.cpp src/mounting.cpp
                                      src/calibration_files.cpp src/dynamics.cpp src/hand_eye.cpp
                                      src/heading.cpp src/heading_files.cpp)
target_include_directories(triton_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_calibration PUBLIC triton_arm triton_board triton_control triton_mcap triton_nav triton_proto triton_shared opencv_core opencv_imgproc
                                                opencv_calib3d opencv_aruco opencv_imgcodecs)
triton_strict(triton_calibration)
triton_autonomy_target(triton_calibration)

add_executable(triton-calibrate tools/triton_calibrate.cpp tools/calibrate_heading.cpp)
target_link_libraries(triton-calibrate PRIVATE triton_calibration triton_shared opencv_imgcodecs CLI11::CLI11)
triton_strict(triton-calibrate)
triton_autonomy_target(triton-calibrate)
