# triton_arm: ECA ARM5E kinematics, homing, visual servoing, grasp planning and
# the J+ controller. Onboard autonomy: no I/O, never links the sim.
add_library(triton_arm STATIC src/kinematics.cpp src/homing.cpp src/servo.cpp src/planner.cpp
                             src/touch.cpp src/centre.cpp)
target_include_directories(triton_arm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_arm PUBLIC triton_proto triton_perception Eigen3::Eigen)
triton_strict(triton_arm)
triton_autonomy_target(triton_arm)
