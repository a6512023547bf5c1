triton_add_gtest(test_system LABELS integration
  SOURCES test_three_processes.cpp test_sim_clock.cpp
  LIBS triton_shared)
add_dependencies(test_system triton-vehicle triton-gateway triton-ctl triton-sim triton-demo
                 triton-keygen)

# The demo itself is tested: ./triton demo runs exactly this, here as fast as the processes
# go (lock-step), with the report checked by tests/system/check_demo.py.
find_program(TRITON_DEBIAN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TRITON_DEBIAN_PYTHON)
  set(_demo ${TRITON_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_demo.py
      --bin-dir ${CMAKE_BINARY_DIR}/bin --root ${PROJECT_SOURCE_DIR})
  add_test(NAME demo.tank COMMAND ${_demo} --scenario tank)
  add_test(NAME demo.abort_dock_approach COMMAND ${_demo} --scenario tank --abort-in DOCK_APPROACH)
  add_test(NAME demo.sea COMMAND ${_demo} --scenario sea)
  add_test(NAME demo.intervention COMMAND ${_demo} --scenario tank --intervention)
  # The link-loss failsafe (docs/acoustic.md): the gateway killed in the phase, restarted 20 s
  # after the vehicle's failsafe acted, then the operator resumes.
  add_test(NAME demo.link_loss_dock_approach
           COMMAND ${_demo} --scenario tank --link-loss-in DOCK_APPROACH
                   --expect-failsafe "stop and hold station")
  add_test(NAME demo.link_loss_dock_push
           COMMAND ${_demo} --scenario tank --link-loss-in DOCK_PUSH
                   --expect-failsafe "stay docked and hold")
  add_test(NAME demo.link_loss_valve_turn
           COMMAND ${_demo} --scenario tank --intervention --link-loss-in VALVE_TURN
                   --expect-failsafe "finish the safe part, park the arm, hold")
  set_tests_properties(demo.link_loss_valve_turn PROPERTIES LABELS integration TIMEOUT 900)
  set_tests_properties(demo.tank demo.abort_dock_approach demo.link_loss_dock_approach
                       demo.link_loss_dock_push PROPERTIES LABELS integration TIMEOUT 300)
  set_tests_properties(demo.intervention PROPERTIES LABELS integration TIMEOUT 600)
  set_tests_properties(demo.sea PROPERTIES LABELS slow TIMEOUT 600)
  # Two trees of numbers: the simulator's truth and the vehicle's beliefs share no file
  # (docs/simulator.md "Two trees of numbers").
  add_test(NAME file_trees.no_file_read_by_both
           COMMAND ${TRITON_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_file_trees.py
                   --bin-dir ${CMAKE_BINARY_DIR}/bin --root ${PROJECT_SOURCE_DIR})
  set_tests_properties(file_trees.no_file_read_by_both PROPERTIES LABELS integration TIMEOUT 300)
endif()
