#include <gtest/gtest.h>

#include <cmath>

#include "triton/acoustic/bits.hpp"

using namespace triton::acoustic;

TEST(AcousticBits, WriterPacksMsbFirstAndReaderReadsBack) {
  BitWriter w;
  w.write(0b101, 3);
  w.write(0xFF, 8);
  w.write(0, 1);
  w.write(0xABCD, 16);
  EXPECT_EQ(w.bit_count(), 28u);
  ASSERT_EQ(w.bytes().size(), 4u);
  EXPECT_EQ(w.bytes()[0], 0b10111111);
  EXPECT_EQ(w.bytes()[1], 0b11100000 | 0b1010);
  EXPECT_EQ(w.bytes()[2], 0xBC);
  EXPECT_EQ(w.bytes()[3], 0xD0);
  BitReader r(w.bytes());
  EXPECT_EQ(r.read(3), 0b101u);
  EXPECT_EQ(r.read(8), 0xFFu);
  EXPECT_EQ(r.read(1), 0u);
  EXPECT_EQ(r.read(16), 0xABCDu);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.bits_left(), 4u);
}

TEST(AcousticBits, ReaderNeverReadsPastTheEnd) {
  const Bytes b{0xFF};
  BitReader r(b);
  EXPECT_EQ(r.read(6), 0x3Fu);
  EXPECT_EQ(r.read(3), 0u);  // only 2 bits left
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.read(1), 0u);
  EXPECT_EQ(r.bits_left(), 0u);
}

TEST(AcousticBits, FieldSaturatesOrRejects) {
  const Field sat{-10.0, 0.5, 5, OutOfRange::kSaturate};  // -10 .. 5.5
  const Field rej{-10.0, 0.5, 5, OutOfRange::kReject};
  EXPECT_DOUBLE_EQ(sat.max(), 5.5);
  std::uint64_t k = 99;
  ASSERT_TRUE(sat.quantise(100.0, &k));
  EXPECT_EQ(k, 31u);
  ASSERT_TRUE(sat.quantise(-100.0, &k));
  EXPECT_EQ(k, 0u);
  ASSERT_TRUE(sat.quantise(0.26, &k));
  EXPECT_DOUBLE_EQ(sat.value(k), 0.5);
  k = 7;
  EXPECT_FALSE(rej.quantise(5.8, &k));
  EXPECT_FALSE(rej.quantise(-10.3, &k));
  EXPECT_FALSE(sat.quantise(std::nan(""), &k));
  EXPECT_EQ(k, 7u);
  ASSERT_TRUE(rej.quantise(5.7, &k));  // within half a step of the top
  EXPECT_EQ(k, 31u);
}

TEST(AcousticBits, ModularTimeUnwrapsToTheReference) {
  const ModularTime t{0.1, 8};  // period 25.6 s
  EXPECT_NEAR(t.period_s(), 25.6, 1e-12);
  const double stamp = 1000.3;
  const auto k = t.encode(stamp);
  EXPECT_NEAR(t.decode(k, 1000.3 + 12.0), stamp, 1e-9);
  EXPECT_NEAR(t.decode(k, 1000.3 - 12.0), stamp, 1e-9);
  EXPECT_NEAR(t.decode(k, 1000.3 + 13.0), stamp + 25.6, 1e-9);  // beyond half a period: aliases
  EXPECT_NEAR(t.decode(t.encode(-3.0), 0.0), -3.0, 1e-9);
}
