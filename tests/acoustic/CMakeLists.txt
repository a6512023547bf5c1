# Tests of shared/acoustic (triton_acoustic): bit packing, the frame codec, authentication,
# USBLLONG lines, the link's queue and retries, the modem emulator and the AT driver.
triton_add_gtest(test_acoustic LABELS unit
  SOURCES test_bits.cpp test_codec.cpp test_auth.cpp test_usbl.cpp test_acoustic_link.cpp
          test_modem.cpp test_at_driver.cpp
  LIBS triton_acoustic)
