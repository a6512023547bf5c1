# triton-campaign: docking trials in lock-step in-process (simulator + onboard autonomy),
# scored with ground truth (docs/campaigns.md). triton_campaign is the trial runner the tool
# and tests/autonomy share; it links the simulator, so it is never an autonomy target.
add_library(triton_campaign STATIC campaign.cpp heading_run.cpp)
target_include_directories(triton_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(triton_campaign PUBLIC triton_autonomy triton_calibration triton_sim opencv_imgproc
                                             opencv_imgcodecs)
triton_strict(triton_campaign)
triton_sim_target(triton_campaign)

add_executable(triton-campaign triton_campaign.cpp)
target_link_libraries(triton-campaign PRIVATE triton_campaign Threads::Threads)
target_compile_definitions(triton-campaign PRIVATE TRITON_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
triton_strict(triton-campaign)
triton_sim_target(triton-campaign)

# bench-manip: valve and marker detection ms/frame beside bare cv::aruco::detectMarkers
# (run by ./triton bench with every bin/bench-*).
add_executable(bench-manip bench_manip.cpp)
target_link_libraries(bench-manip PRIVATE triton_campaign triton_shared opencv_aruco)
target_compile_definitions(bench-manip PRIVATE TRITON_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
triton_strict(bench-manip)
triton_sim_target(bench-manip)

# triton-sim-dynamics-run: the simulated tank day's dynamics run to an MCAP recording
# (./triton calibrate; docs/calibration.md).
add_executable(triton-sim-dynamics-run sim_dynamics_run.cpp)
target_link_libraries(triton-sim-dynamics-run PRIVATE triton_campaign triton_mcap CLI11::CLI11)
triton_strict(triton-sim-dynamics-run)
triton_sim_target(triton-sim-dynamics-run)

# The simulated tank day's hand-eye run as an MCAP recording (triton-calibrate hand-eye).
add_executable(triton-sim-hand-eye-run sim_hand_eye_run.cpp)
target_link_libraries(triton-sim-hand-eye-run PRIVATE triton_campaign triton_mcap CLI11::CLI11)
triton_strict(triton-sim-hand-eye-run)
triton_sim_target(triton-sim-hand-eye-run)
# triton-sim-heading-run: the simulated tank day's heading run (DVL yaw, AHRS heading offset) to
# an MCAP recording (./triton calibrate; docs/calibration.md).
add_executable(triton-sim-heading-run sim_heading_run.cpp)
target_link_libraries(triton-sim-heading-run PRIVATE triton_campaign triton_mcap CLI11::CLI11)
triton_strict(triton-sim-heading-run)
triton_sim_target(triton-sim-heading-run)
