triton_add_gtest(test_health LABELS unit SOURCES test_sensor_health.cpp LIBS triton_health)
