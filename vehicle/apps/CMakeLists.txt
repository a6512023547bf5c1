# Node shells of the vehicle side.
add_executable(triton-vehicle triton_vehicle.cpp)
target_link_libraries(triton-vehicle PRIVATE triton_autonomy triton_calibration triton_mission triton_shared triton_link_node)
triton_strict(triton-vehicle)
triton_autonomy_target(triton-vehicle)
# config_root "" means this source tree (the development default; a deployment sets it).
target_compile_definitions(triton-vehicle PRIVATE TRITON_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
