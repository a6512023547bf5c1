triton_add_gtest(test_shared LABELS unit
  SOURCES test_config.cpp test_messaging.cpp test_components.cpp test_state_file.cpp test_tcp.cpp
  LIBS triton_shared triton_mission triton_gateway)
triton_add_gtest(test_geometry LABELS unit
  SOURCES test_geometry.cpp
  LIBS triton_geometry)
triton_add_gtest(test_curve LABELS unit
  SOURCES test_curve.cpp
  LIBS triton_shared)
triton_add_gtest(test_mcap LABELS unit
  SOURCES test_mcap.cpp
  LIBS triton_mcap triton_shared triton_proto)
