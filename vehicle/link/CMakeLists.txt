# triton_link: the vehicle side of the surface links (components, no I/O): acoustic endpoint
# (command verify + duplicate filter, USBL fix -> hw::UsblFix, status/ack queue) and the
# link-loss failsafe table. Links the acoustic codec (shared/acoustic, dependency-light).
add_library(triton_link STATIC src/acoustic_endpoint.cpp src/failsafe.cpp)
target_include_directories(triton_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_link PUBLIC triton_acoustic triton_proto)
triton_strict(triton_link)
triton_autonomy_target(triton_link)

# Node-side helper for the vehicle shell: the vehicle modem over TCP in front of the endpoint.
add_library(triton_link_node STATIC src/acoustic_port.cpp)
target_link_libraries(triton_link_node PUBLIC triton_link triton_shared)
triton_strict(triton_link_node)
triton_autonomy_target(triton_link_node)
