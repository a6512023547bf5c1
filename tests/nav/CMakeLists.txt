triton_add_gtest(test_nav LABELS unit SOURCES test_ekf.cpp LIBS triton_nav triton_shared)

# On the simulator's sensor models (only when the simulator is in the build).
if(TARGET triton_sim)
  triton_add_gtest(test_nav_sim LABELS unit SOURCES test_nav_sim.cpp LIBS triton_nav triton_sim triton_shared)
endif()
