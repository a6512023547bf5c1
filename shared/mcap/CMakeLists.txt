# triton_mcap: MCAP writer and reader for protobuf recordings (docs/protocol.md, "Recording").
add_library(triton_mcap STATIC src/mcap.cpp)
target_include_directories(triton_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_mcap PUBLIC protobuf::libprotobuf)
triton_strict(triton_mcap)

# bench-mcap: fsync at each flush beside none, replay index beside the whole file in memory.
add_executable(bench-mcap bench/bench_mcap.cpp)
target_link_libraries(bench-mcap PRIVATE triton_mcap)
triton_strict(bench-mcap)
