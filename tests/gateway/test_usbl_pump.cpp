// gateway::UsblLinePump: the USBL head's byte stream cut into lines, parsed, rejections
// counted and said with a limit, a stream without line ends dropped.
#include <gtest/gtest.h>

#include "triton/config.hpp"
#include "triton/gateway/usbl_pump.hpp"

using triton::gateway::UsblLinePump;

namespace {

triton::config::UsblParserConfig head() {
  return triton::config::parse<triton::config::UsblParserConfig>(
      "vehicle_address: 2 panel_address: 3 head_n_m: 10 head_e_m: -5 head_d_m: 1 "
      "min_sigma_m: 0.2 max_age_s: 30 max_future_s: 1",
      "test");
}

const std::string kPanelLine =
    "USBLLONG,1005.500,1003.250,3,1.0,2.0,3.0,3.000,40.000,-25.000,0.01,-0.02,1.50,0.031,-48,"
    "210,0.35\r\n";
const std::string kVehicleLine =
    "USBLLONG,1006.0,1005.9,2,0,0,0,0,0,-10,0,0,0,0.0067,-50,200,0.05\n";

}  // namespace

TEST(UsblLinePump, LinesSplitAcrossReadsGiveTheirFixesInOrder) {
  UsblLinePump pump(head());
  const std::string both = kPanelLine + kVehicleLine;
  std::vector<triton::hw::UsblFix> fixes;
  // One byte at a time: a line is parsed only when its end has come.
  for (std::size_t i = 0; i < both.size(); ++i) {
    auto out = pump.update(std::string_view(both).substr(i, 1), 1006.0);
    EXPECT_TRUE(out.log.empty());
    for (auto& f : out.fixes)
      fixes.push_back(f);
    if (i + 1 < kPanelLine.size()) {
      EXPECT_TRUE(fixes.empty()) << i;
    }
  }
  ASSERT_EQ(fixes.size(), 2u);
  EXPECT_EQ(fixes[0].transponder_id(), 3u);
  EXPECT_DOUBLE_EQ(fixes[0].p_w_m().x(), 50.0);
  EXPECT_EQ(fixes[1].transponder_id(), 2u);
  EXPECT_EQ(pump.counts().accepted, 2u);
  EXPECT_EQ(pump.waiting_bytes(), 0u);
}

TEST(UsblLinePump, RejectionsAreCountedAndSaidTheFirstThreeAndEveryHundredthTime) {
  UsblLinePump pump(head());
  std::string junk;
  for (int i = 0; i < 250; ++i)
    junk += "$GPGGA,not a usbl line\n";
  const auto out = pump.update(junk + kPanelLine, 1006.0);
  EXPECT_EQ(pump.counts().rejected, 250u);
  ASSERT_EQ(out.fixes.size(), 1u);  // a good line after junk still counts
  ASSERT_EQ(out.log.size(), 5u);    // 1, 2, 3, 100, 200
  EXPECT_NE(out.log[0].find("USBL line rejected ("), std::string::npos) << out.log[0];
  EXPECT_NE(out.log[0].find("), 1 so far"), std::string::npos) << out.log[0];
  EXPECT_NE(out.log[3].find("100 so far"), std::string::npos) << out.log[3];
  EXPECT_NE(out.log[4].find("200 so far"), std::string::npos) << out.log[4];
}

TEST(UsblLinePump, FourKilobytesWithoutALineEndAreDropped) {
  UsblLinePump pump(head());
  pump.update(std::string(UsblLinePump::kMaxLineBytes, 'x'), 1006.0);
  EXPECT_EQ(pump.waiting_bytes(), UsblLinePump::kMaxLineBytes);  // at the limit: kept
  pump.update("x", 1006.0);
  EXPECT_EQ(pump.waiting_bytes(), 0u);  // over it: not a USBLLONG stream
  // The stream goes on as new.
  const auto out = pump.update(kVehicleLine, 1006.0);
  EXPECT_EQ(out.fixes.size(), 1u);
  EXPECT_EQ(pump.counts().rejected, 0u);
}

TEST(UsblLinePump, TheClockCheckUsesTheReceiversClock) {
  auto cfg = head();
  cfg.set_max_clock_offset_s(60);
  UsblLinePump pump(cfg);
  EXPECT_EQ(pump.update(kVehicleLine, 1006.0).fixes.size(), 1u);
  const auto far = pump.update(kVehicleLine, 1006.0 + 86400);
  EXPECT_TRUE(far.fixes.empty());
  EXPECT_EQ(pump.counts().rejected, 1u);
}
