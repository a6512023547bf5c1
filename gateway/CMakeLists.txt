# The surface gateway: relay components (no I/O) and the node shell.
add_library(triton_gateway STATIC src/command_relay.cpp src/authority.cpp src/acoustic_link.cpp
                               src/link_router.cpp src/usbl_pump.cpp)
target_include_directories(triton_gateway PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_gateway PUBLIC triton_shared triton_acoustic)
triton_strict(triton_gateway)
triton_domain(triton_gateway gateway)
# The gateway's MCAP recording (writes a file: node side).
add_library(triton_gateway_record STATIC src/recorder.cpp)
target_include_directories(triton_gateway_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_gateway_record PUBLIC triton_mcap triton_shared)
triton_strict(triton_gateway_record)
triton_domain(triton_gateway_record gateway)

add_executable(triton-gateway apps/triton_gateway.cpp)
target_link_libraries(triton-gateway PRIVATE triton_gateway triton_gateway_record)
triton_strict(triton-gateway)
triton_domain(triton-gateway gateway)
