# triton-keygen: CURVE key pairs for the gateway and the consoles.
add_executable(triton-keygen triton_keygen.cpp)
target_link_libraries(triton-keygen PRIVATE triton_shared)
triton_strict(triton-keygen)
