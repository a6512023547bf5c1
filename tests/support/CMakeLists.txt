# triton_test_support: the helpers tests and benches share (paths to the sources and the built
# programs, processes, seeded truth and rendered frames). Header-only.
add_library(triton_test_support INTERFACE)
target_include_directories(triton_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
# Where tests find the sources (config/, data) and the built programs; the environment
# (TRITON_SOURCE_DIR, TRITON_BIN_DIR) overrides them.
target_compile_definitions(triton_test_support INTERFACE
  TRITON_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}" TRITON_BIN_DIR_DEFAULT="${CMAKE_BINARY_DIR}/bin")
