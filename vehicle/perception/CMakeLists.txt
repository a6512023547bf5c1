# triton_perception: front-camera panel detector (onboard autonomy, no I/O in
# the component), and the triton-detect tool that runs it on image files.
add_library(triton_perception STATIC src/panel_detector.cpp src/valve_detector.cpp src/marker_detector.cpp
                                     src/handle_detector.cpp)
target_include_directories(triton_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(triton_perception SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(triton_perception PUBLIC triton_proto triton_board triton_geometry Eigen3::Eigen opencv_core opencv_imgproc
                                               opencv_features2d opencv_calib3d opencv_aruco)
triton_strict(triton_perception)
triton_autonomy_target(triton_perception)

add_executable(triton-detect tools/triton_detect.cpp)
target_link_libraries(triton-detect PRIVATE triton_perception triton_shared opencv_imgcodecs)
triton_strict(triton-detect)
triton_autonomy_target(triton-detect)
