# triton_autonomy: the onboard pipeline (EKF, panel detector, docking manoeuvre, cascade
# controller, mission phases) as one component with no I/O, plus a config loader (file I/O,
# used by node shells and tools, not by the component).
add_library(triton_autonomy STATIC src/autonomy.cpp src/manipulation.cpp src/load_config.cpp
                                   src/input_buffer.cpp)
target_include_directories(triton_autonomy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_autonomy PUBLIC triton_mission triton_nav triton_perception
                                             triton_docking triton_arm triton_calibration triton_link triton_health triton_shared
                                             opencv_imgcodecs)
triton_strict(triton_autonomy)
triton_autonomy_target(triton_autonomy)
