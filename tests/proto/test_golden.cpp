// Golden bytes: an accidental change of the wire format fails here. If a
// change is intended, follow the versioning rules in docs/protocol.md and
// update the bytes in the same commit, saying why.
#include <gtest/gtest.h>

#include <zmq.hpp>

#include "golden_messages.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton_test_hex.hpp"

namespace {

using triton::test::hex;

std::string unhex(const std::string& h) {
  std::string out;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) {
    out += static_cast<char>(std::stoi(h.substr(i, 2), nullptr, 16));
  }
  return out;
}

constexpr const char* kStart = "0a046f702d3110071a026f70210000000000448f405200";
constexpr const char* kAck =
    "0a0f0900000000008028401a046735303012046f702d31180722026f7028033a05706861736541000000000000e0"
    "3f";
constexpr const char* kMission =
    "0a0b090000000000000c4010091006180131000000000000f83f4206646f636b6564";
constexpr const char* kUsbl =
    "0a0909000000000000594010021802221b0900000000000024401100000000000004c0190000000000001040290000"
    "00000000f03f";

}  // namespace

TEST(Golden, CommandBytes) {
  EXPECT_EQ(hex(golden::start_command().SerializeAsString()), kStart);
  triton::cmd::Command c;
  ASSERT_TRUE(c.ParseFromString(unhex(kStart)));
  EXPECT_EQ(c.command_id(), "op-1");
  EXPECT_EQ(c.sequence(), 7u);
  EXPECT_EQ(c.action_case(), triton::cmd::Command::kStart);
}

TEST(Golden, AckBytes) {
  EXPECT_EQ(hex(golden::rejected_ack().SerializeAsString()), kAck);
  triton::cmd::Ack a;
  ASSERT_TRUE(a.ParseFromString(unhex(kAck)));
  EXPECT_EQ(a.result(), triton::cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_DOUBLE_EQ(a.round_trip_s(), 0.5);
}

TEST(Golden, MissionStatusBytes) {
  EXPECT_EQ(hex(golden::mission_status().SerializeAsString()), kMission);
  triton::telemetry::MissionStatus s;
  ASSERT_TRUE(s.ParseFromString(unhex(kMission)));
  EXPECT_EQ(s.phase(), triton::telemetry::PHASE_DOCK_PUSH);
  EXPECT_EQ(s.last_event(), "docked");
}

TEST(Golden, UsblFixBytes) {
  EXPECT_EQ(hex(golden::usbl_fix().SerializeAsString()), kUsbl);
  triton::hw::UsblFix f;
  ASSERT_TRUE(f.ParseFromString(unhex(kUsbl)));
  EXPECT_EQ(f.role(), triton::hw::TRANSPONDER_PANEL);
  EXPECT_DOUBLE_EQ(f.p_w_m().y(), -2.5);
}

TEST(Golden, EnumNumbersAreFrozen) {
  // Renumbering an enum silently changes meaning on the wire.
  EXPECT_EQ(triton::telemetry::PHASE_IDLE, 1);
  EXPECT_EQ(triton::telemetry::PHASE_DOCK_PUSH, 6);
  EXPECT_EQ(triton::telemetry::PHASE_DONE, 15);
  EXPECT_EQ(triton::telemetry::PHASE_ABORT, 16);
  EXPECT_EQ(triton::cmd::RESULT_ACCEPTED, 1);
  EXPECT_EQ(triton::cmd::RESULT_DONE, 7);
  EXPECT_EQ(triton::cmd::RESULT_UNKNOWN, 8);
}

TEST(Golden, TopicFrameLayout) {
  zmq::context_t ctx;
  triton::msg::Publisher pub(ctx, "inproc://golden");
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "");
  sub.connect("inproc://golden");
  pub.publish(triton::msg::topics::kMissionStatus, golden::mission_status());
  zmq::message_t topic, payload;
  ASSERT_TRUE(sub.recv(topic, zmq::recv_flags::none));
  ASSERT_TRUE(topic.more());
  ASSERT_TRUE(sub.recv(payload, zmq::recv_flags::none));
  EXPECT_FALSE(payload.more());
  EXPECT_EQ(topic.to_string(), "tlm.mission");
  EXPECT_EQ(hex(payload.to_string()), kMission);
}
