# The real triton-gateway process on loopback (CURVE, authority, recording).
triton_add_gtest(test_gateway_process LABELS integration
  SOURCES test_gateway_process.cpp
  LIBS triton_shared triton_mcap triton_gateway triton_link_node triton_sim_usbllong)
add_dependencies(test_gateway_process triton-gateway triton-keygen triton-ctl triton-modem-emu
                 triton-vehicle)
# Gateway components (no I/O).
triton_add_gtest(test_gateway LABELS unit
  SOURCES test_authority.cpp test_link_router.cpp test_usbl_pump.cpp
  LIBS triton_gateway)
# The gateway's recording (files in the test's temporary directory).
triton_add_gtest(test_gateway_record LABELS unit
  SOURCES test_recorder.cpp
  LIBS triton_gateway_record)
# The USBL relay: the simulator's USBLLONG TCP output read by the gateway's parser.
if(TARGET triton_sim_usbllong)
  triton_add_gtest(test_usbllong_relay LABELS unit
    SOURCES test_usbllong_relay.cpp
    LIBS triton_sim_usbllong triton_acoustic)
endif()
