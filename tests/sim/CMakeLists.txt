# Simulator tests. Fast unit tests; they link the simulator.
triton_add_gtest(test_sim_dynamics LABELS unit SOURCES test_dynamics.cpp LIBS triton_sim)
triton_add_gtest(test_sim_sensors LABELS unit SOURCES test_sensors.cpp LIBS triton_sim)
triton_add_gtest(test_sim_camera LABELS unit SOURCES test_camera.cpp LIBS triton_sim)
triton_add_gtest(test_sim_world LABELS unit SOURCES test_world.cpp test_actuator_watchdog.cpp
                 LIBS triton_sim)
triton_add_gtest(test_sim_scenarios LABELS unit SOURCES test_scenarios.cpp LIBS triton_sim)
triton_add_gtest(test_sim_as_built LABELS unit SOURCES test_as_built.cpp LIBS triton_sim)
triton_add_gtest(test_sim_faults LABELS unit SOURCES test_sensor_faults.cpp LIBS triton_sim)

# The process over real sockets (spawns bin/triton-sim).
triton_add_gtest(test_sim_process LABELS integration SOURCES test_sim_process.cpp LIBS triton_sim triton_shared TIMEOUT 120)
add_dependencies(test_sim_process triton-sim)
triton_add_gtest(test_sim_manipulation LABELS unit SOURCES test_manipulation.cpp LIBS triton_sim)
triton_add_gtest(test_sim_contacts LABELS unit SOURCES test_contacts.cpp LIBS triton_sim)

# The ground-truth channel is not reachable from the vehicle's targets.
add_test(NAME SimTruthUnreachableFromVehicle
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_truth_unreachable.cmake)
set_tests_properties(SimTruthUnreachableFromVehicle PROPERTIES LABELS unit TIMEOUT 60)
