# Tests of vehicle/mission: the executive in driven mode (the autonomy owns the phase logic).
triton_add_gtest(test_executive_driven LABELS unit
  SOURCES test_executive.cpp
  LIBS triton_mission)
