# The supervisor console: model unit tests and the QTest suite against real
# processes (offscreen platform).
if(NOT TARGET triton_console)
  return()
endif()

triton_add_gtest(test_console_model LABELS unit
  SOURCES test_console_model.cpp
  LIBS triton_console triton_mission)

add_executable(test_console_live test_console_live.cpp)
set_target_properties(test_console_live PROPERTIES AUTOMOC ON
                      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(test_console_live PRIVATE triton_test_support triton_console Qt5::Test)
triton_strict(test_console_live)
add_dependencies(test_console_live triton-vehicle triton-gateway triton-keygen)
add_test(NAME ground.console_live COMMAND test_console_live)
set_tests_properties(ground.console_live PROPERTIES LABELS integration TIMEOUT 120
                     ENVIRONMENT "QT_QPA_PLATFORM=offscreen")

triton_add_gtest(test_console_views LABELS unit
  SOURCES test_console_views.cpp
  LIBS triton_console)

# The console on a recorded intervention run of the real processes (triton-demo, ~30-60 s).
triton_add_gtest(test_console_intervention LABELS integration TIMEOUT 240
  SOURCES test_console_intervention.cpp
  LIBS triton_console)
add_dependencies(test_console_intervention triton-demo triton-vehicle triton-gateway triton-sim
                 triton-keygen triton-modem-emu)
