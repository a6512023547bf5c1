# triton_health: the vehicle's sensor-health monitor and its reaction table (a component, no
# I/O).
add_library(triton_health STATIC src/sensor_health.cpp)
target_include_directories(triton_health PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_health PUBLIC triton_proto triton_shared triton_geometry)
triton_strict(triton_health)
triton_autonomy_target(triton_health)
