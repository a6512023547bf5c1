# Tests of vehicle/control (allocation, PID, cascade: config, modes, closed loop against a
# small plant integrating the paper's identified model, tests/support/triton_test_plant.hpp).
triton_add_gtest(test_control LABELS unit
  SOURCES test_allocation.cpp test_pid.cpp test_cascade.cpp
  LIBS triton_control)

# Closed loop against the simulator's vehicle dynamics (tests may link the simulator; the
# control library never does). Only when the simulator library is part of the build.
if(TARGET triton_sim)
  triton_add_gtest(test_control_sim LABELS unit
    SOURCES test_control_sim.cpp
    LIBS triton_control triton_sim)
endif()
