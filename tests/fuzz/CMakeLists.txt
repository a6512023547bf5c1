# Fuzzing of every decoder that meets outside bytes (docs/fuzzing.md). The targets and the
# mutator build with any compiler; test_fuzz runs them as a bounded, seeded ctest, and with
# clang and TRITON_LIBFUZZER each target is also a libFuzzer program (fuzz-<target>).
add_library(triton_fuzz_targets STATIC targets.cpp mutator.cpp)
target_include_directories(triton_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(triton_fuzz_targets PUBLIC triton_mcap triton_shared triton_acoustic
                                                 triton_mission triton_gateway triton_perception)
set(triton_fuzz_names mcap config camera_yaml command at)
if(TARGET triton_console)  # the console's telemetry intake, when Qt is there
  target_link_libraries(triton_fuzz_targets PUBLIC triton_console)
  target_compile_definitions(triton_fuzz_targets PRIVATE TRITON_FUZZ_CONSOLE)
  list(APPEND triton_fuzz_names console)
endif()
triton_strict(triton_fuzz_targets)
triton_add_gtest(test_fuzz LABELS unit SOURCES test_fuzz.cpp LIBS triton_fuzz_targets)

if(TRITON_LIBFUZZER)
  foreach(t ${triton_fuzz_names})
    add_executable(fuzz-${t} libfuzzer_main.cpp)
    target_compile_definitions(fuzz-${t} PRIVATE TRITON_FUZZ_TARGET="${t}")
    target_compile_options(fuzz-${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz-${t} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz-${t} PRIVATE triton_fuzz_targets)
    triton_strict(fuzz-${t})
  endforeach()
endif()
