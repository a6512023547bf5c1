# triton_acoustic: the acoustic link components (no I/O besides the key-file loader): bit-packed
# codec, command authentication, USBLLONG parser/writer, queue with TTL, ack/retry, modem
# emulator core and the Evologics S2C AT-subset text codec. Dependency-light on purpose: the
# vehicle will link the codec too (triton_proto, triton_shared, OpenSSL libcrypto only).
find_package(OpenSSL REQUIRED)
add_library(triton_acoustic STATIC
  src/bits.cpp
  src/codec.cpp
  src/auth.cpp
  src/usbl.cpp
  src/link.cpp
  src/modem.cpp
  src/at_driver.cpp
)
target_include_directories(triton_acoustic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triton_acoustic PUBLIC triton_proto triton_shared PRIVATE OpenSSL::Crypto)
triton_strict(triton_acoustic)

# bench-acoustic: codec ns/message beside protobuf, goodput under loss (simulated time).
add_executable(bench-acoustic bench/bench_acoustic.cpp)
target_link_libraries(bench-acoustic PRIVATE triton_acoustic)
triton_strict(bench-acoustic)

# fuzz-acoustic: libFuzzer target over every decoder/parser; needs clang (-fsanitize=fuzzer).
# Built in the TRITON_LIBFUZZER configuration (./triton fuzz); the default suite uses the
# seeded random-mutation tests in tests/acoustic instead.
if(TRITON_LIBFUZZER)
  add_executable(fuzz-acoustic fuzz/fuzz_acoustic.cpp)
  target_compile_options(fuzz-acoustic PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz-acoustic PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz-acoustic PRIVATE triton_acoustic)
  triton_strict(fuzz-acoustic)
endif()

# triton-modem-emu: the emulator as a process, one TCP AT end per modem.
add_executable(triton-modem-emu apps/triton_modem_emu.cpp)
target_link_libraries(triton-modem-emu PRIVATE triton_acoustic triton_shared)
triton_strict(triton-modem-emu)
