# Tests of vehicle/docking: the manoeuvre's logic, closed loop with the controller and the
# plant (tests/support/triton_test_plant.hpp), and on the simulator with the EKF.
if(TARGET triton_docking)
  triton_add_gtest(test_docking LABELS unit
    SOURCES test_docking.cpp
    LIBS triton_docking)
endif()
if(TARGET triton_sim AND TARGET triton_docking AND TARGET triton_nav)
  triton_add_gtest(test_docking_sim LABELS integration
    SOURCES test_docking_sim.cpp
    LIBS triton_docking triton_sim triton_nav)
endif()
