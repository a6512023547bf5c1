triton_add_gtest(test_link LABELS unit
  SOURCES test_link.cpp
  LIBS triton_link triton_gateway)
