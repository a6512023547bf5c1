#include <gtest/gtest.h>

#include <random>

#include "triton/acoustic/codec.hpp"
#include "triton/acoustic/usbl.hpp"
#include "triton/config.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {
config::UsblParserConfig head_config() {
  return triton::config::parse<config::UsblParserConfig>(
      "vehicle_address: 2 panel_address: 3 head_n_m: 10 head_e_m: -5 head_d_m: 1 "
      "min_sigma_m: 0.2 max_age_s: 30 max_future_s: 1",
      "test");
}
}  // namespace

TEST(AcousticUsbl, ParsesALineIntoAFixInW) {
  UsblParser p(head_config());
  hw::UsblFix f;
  // E=3, N=40, U=-25 relative to the head at N=10, E=-5, D=1.
  const std::string line =
      "USBLLONG,1005.500,1003.250,3,1.0,2.0,3.0,3.000,40.000,-25.000,0.01,-0.02,1.50,0.031,-48,"
      "210,0.35\r\n";
  ASSERT_EQ(p.parse(line, &f), UsblLineError::kNone);
  EXPECT_DOUBLE_EQ(f.header().stamp_s(), 1003.25);  // measurement time, not current time
  EXPECT_EQ(f.transponder_id(), 3u);
  EXPECT_EQ(f.role(), hw::TRANSPONDER_PANEL);
  EXPECT_DOUBLE_EQ(f.p_w_m().x(), 50.0);
  EXPECT_DOUBLE_EQ(f.p_w_m().y(), -2.0);
  EXPECT_DOUBLE_EQ(f.p_w_m().z(), 26.0);
  EXPECT_DOUBLE_EQ(f.sigma_m(), 0.35);
  const std::string vline = "USBLLONG,10.0,9.9,2,0,0,0,0,0,-10,0,0,0,0.0067,-50,200,0.05";
  ASSERT_EQ(p.parse(vline, &f), UsblLineError::kNone);
  EXPECT_EQ(f.role(), hw::TRANSPONDER_VEHICLE);
  EXPECT_DOUBLE_EQ(f.sigma_m(), 0.2);  // floored at min_sigma_m
  EXPECT_EQ(p.counts().accepted, 2u);
}

TEST(AcousticUsbl, RejectsMalformedLinesWithAReasonAndCountsThem) {
  UsblParser p(head_config());
  hw::UsblFix f;
  const std::string good = "USBLLONG,10.0,9.9,2,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05";
  struct Case {
    std::string line;
    UsblLineError want;
  };
  const Case cases[] = {
      {"", UsblLineError::kNotUsbllong},
      {"USBLANGLES,1,2,3", UsblLineError::kNotUsbllong},
      {"USBLLONG,10.0,9.9,2", UsblLineError::kFieldCount},
      {good + ",7", UsblLineError::kFieldCount},
      {"USBLLONG,10.0,9.9,2,0,0,0,1,x,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadNumber},
      {"USBLLONG,10.0,9.9,2,0,0,0,1,nan,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadNumber},
      {"USBLLONG,10.0,9.9,2,0,0,0,1,,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadNumber},
      {"USBLLONG,10.0,9.9,2.5,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadAddress},
      {"USBLLONG,10.0,9.9,255,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadAddress},
      {"USBLLONG,10.0,9.9,7,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05",
       UsblLineError::kUnknownAddress},
      {"USBLLONG,10.0,12.0,2,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadTime},
      {"USBLLONG,100.0,9.9,2,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05", UsblLineError::kBadTime},
      {"USBLLONG,10.0,9.9,2,0,0,0,1,2,-1e6,0,0,0,0.0067,-50,200,0.05", UsblLineError::kOutOfRange},
      {"USBLLONG,10.0,9.9,2,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,-1", UsblLineError::kOutOfRange},
  };
  for (const auto& c : cases)
    EXPECT_EQ(p.parse(c.line, &f), c.want) << c.line;
  const auto& n = p.counts();
  EXPECT_EQ(n.accepted, 0u);
  EXPECT_EQ(n.rejected, std::size(cases));
  EXPECT_EQ(n.not_usbllong, 2u);
  EXPECT_EQ(n.field_count, 2u);
  EXPECT_EQ(n.bad_number, 3u);
  EXPECT_EQ(n.bad_address, 2u);
  EXPECT_EQ(n.unknown_address, 1u);
  EXPECT_EQ(n.bad_time, 2u);
  EXPECT_EQ(n.out_of_range, 2u);
  EXPECT_STRNE(to_string(UsblLineError::kBadTime), "?");
}

// A line whose own clock is 20 days ahead of the gateway's (both its current and its measurement
// time, so it passes the line's own checks) is refused against the gateway's clock; a head on
// another time base is not checked when max_clock_offset_s is 0.
TEST(AcousticUsbl, LinesFarFromTheGatewaysClockAreRefused) {
  const double gateway_s = 1.8e9;
  const auto line_at = [](double t) {
    return "USBLLONG," + std::to_string(t) + "," + std::to_string(t - 0.1) +
           ",2,0,0,0,1,2,-10,0,0,0,0.0067,-50,200,0.05";
  };
  auto cfg = head_config();
  ASSERT_DOUBLE_EQ(cfg.max_clock_offset_s(), 10.0);  // the default
  UsblParser p(cfg);
  hw::UsblFix f;
  EXPECT_EQ(p.parse(line_at(gateway_s + 2), &f, gateway_s), UsblLineError::kNone);
  EXPECT_EQ(p.parse(line_at(gateway_s + 20 * 86400.0), &f, gateway_s), UsblLineError::kClockOffset);
  EXPECT_EQ(p.parse(line_at(gateway_s - 60), &f, gateway_s), UsblLineError::kClockOffset);
  EXPECT_EQ(p.counts().clock_offset, 2U);
  EXPECT_EQ(p.counts().accepted, 1U);
  EXPECT_STREQ(to_string(UsblLineError::kClockOffset),
               "current time too far from the gateway's clock");
  cfg.set_max_clock_offset_s(0);
  UsblParser sim_head(cfg);
  EXPECT_EQ(sim_head.parse(line_at(100.0), &f, gateway_s), UsblLineError::kNone);
}

TEST(AcousticUsbl, WriterAndParserRoundTrip) {
  const auto cfg = head_config();
  UsblParser p(cfg);
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(123.456);
  f.set_transponder_id(2);
  f.mutable_p_w_m()->set_x(-300.125);
  f.mutable_p_w_m()->set_y(42.5);
  f.mutable_p_w_m()->set_z(55.25);
  f.set_sigma_m(1.5);
  const std::string line = format_usbllong(f, 125.0, cfg);
  hw::UsblFix g;
  ASSERT_EQ(p.parse(line, &g), UsblLineError::kNone) << line;
  EXPECT_NEAR(g.header().stamp_s(), 123.456, 1e-9);
  EXPECT_EQ(g.role(), hw::TRANSPONDER_VEHICLE);
  EXPECT_NEAR(g.p_w_m().x(), -300.125, 1e-3);
  EXPECT_NEAR(g.p_w_m().y(), 42.5, 1e-3);
  EXPECT_NEAR(g.p_w_m().z(), 55.25, 1e-3);
  EXPECT_NEAR(g.sigma_m(), 1.5, 1e-9);
}

TEST(AcousticUsbl, ConfigIsValidated) {
  auto cfg = head_config();
  cfg.set_panel_address(2);
  EXPECT_THROW(UsblParser{cfg}, std::invalid_argument);
}

// Bounded random mutation of valid lines: the parser returns a reason, never crashes.
TEST(AcousticUsbl, ParserSurvivesRandomMutation) {
  const auto cfg = head_config();
  UsblParser p(cfg);
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(50.0);
  f.set_transponder_id(3);
  f.mutable_p_w_m()->set_x(12.0);
  f.set_sigma_m(0.5);
  const std::string base = format_usbllong(f, 51.0, cfg);
  const std::string alphabet = "0123456789.,-+eE nUSBLG\r\n\x01\xff";
  std::mt19937_64 rng(7);
  for (int i = 0; i < 100000; ++i) {
    std::string m = base;
    for (int k = 1 + static_cast<int>(rng() % 4); k > 0; --k) {
      const std::size_t pos = rng() % (m.size() + 1);
      switch (rng() % 3) {
        case 0:
          if (pos < m.size())
            m[pos] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          m.insert(pos, 1, alphabet[rng() % alphabet.size()]);
          break;
        default:
          if (pos < m.size())
            m.erase(pos, 1 + rng() % 8);
      }
    }
    hw::UsblFix g;
    if (p.parse(m, &g) == UsblLineError::kNone) {
      EXPECT_TRUE(g.role() == hw::TRANSPONDER_VEHICLE || g.role() == hw::TRANSPONDER_PANEL);
      EXPECT_GE(g.sigma_m(), cfg.min_sigma_m());
    }
  }
  EXPECT_EQ(p.counts().accepted + p.counts().rejected, 100000u);
  EXPECT_GT(p.counts().rejected, 50000u);
}

// The relay path: a USBLLONG line parsed at the gateway, sent as a 14-byte frame, decoded on
// the vehicle into the same hw::UsblFix the EKF consumes (measurement time kept).
TEST(AcousticUsbl, ParsedFixCrossesTheLinkAsAFrame) {
  UsblParser p(head_config());
  hw::UsblFix f;
  ASSERT_EQ(p.parse("USBLLONG,1700000010.250,1700000007.125,2,0,0,0,12.5,-40.25,-30.0,0,0,0,"
                    "0.034,-50,200,0.4",
                    &f),
            UsblLineError::kNone);
  Bytes frame;
  ASSERT_EQ(encode_usbl_fix(f, &frame), CodecStatus::kOk);
  EXPECT_EQ(frame.size(), kUsblFixBytes);
  hw::UsblFix v;
  ASSERT_EQ(decode_usbl_fix(frame, 1700000012.0, &v), CodecStatus::kOk);  // vehicle clock
  EXPECT_NEAR(v.header().stamp_s(), 1700000007.125, 1e-6);
  EXPECT_EQ(v.role(), hw::TRANSPONDER_VEHICLE);
  EXPECT_EQ(v.transponder_id(), 2u);
  EXPECT_NEAR(v.p_w_m().x(), 10 - 40.25, 0.0125);
  EXPECT_NEAR(v.p_w_m().y(), -5 + 12.5, 0.0125);
  EXPECT_NEAR(v.p_w_m().z(), 1 + 30.0, 0.0125);
  EXPECT_NEAR(v.sigma_m(), 0.4, 0.025);
}
