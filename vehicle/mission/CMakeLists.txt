# triton_mission: the mission executive (onboard autonomy, no I/O).
add_library(triton_mission STATIC src/executive.cpp)
target_include_directories(triton_mission PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_mission PUBLIC triton_shared triton_geometry)
triton_strict(triton_mission)
triton_autonomy_target(triton_mission)
