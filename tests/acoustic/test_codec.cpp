#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/codec.hpp"
#include "triton/failsafe_action.hpp"
#include "triton_test_hex.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {

using triton::test::hex;

const IssuerTable kIssuers{"gateway", "operator"};

VehicleStatus sample_status() {
  VehicleStatus s;
  s.mission.set_phase(telemetry::PHASE_DOCK_APPROACH);
  s.mission.set_step_mode(true);
  s.mission.set_phase_attempt(2);
  s.mission.set_time_in_phase_s(42.4);
  s.mission.set_mission_time_s(1234.0);
  s.nav.mutable_header()->set_stamp_s(1000.25);
  s.nav.mutable_header()->set_seq(300);
  s.nav.set_initialised(true);
  s.nav.mutable_p_w_b_m()->set_x(12.5);
  s.nav.mutable_p_w_b_m()->set_y(-3.25);
  s.nav.mutable_p_w_b_m()->set_z(8.0);
  s.nav.set_yaw_rad(0.5);
  for (int i = 0; i < 36; ++i)
    s.nav.add_covariance(i % 7 == 0 ? 0.04 : 0.0);
  s.panel.set_initialised(true);
  s.panel.mutable_p_w_p_m()->set_x(20.0);
  s.panel.mutable_p_w_p_m()->set_y(-4.0);
  s.panel.mutable_p_w_p_m()->set_z(10.0);
  s.panel.set_yaw_rad(-3.0);
  for (int i = 0; i < 36; ++i)
    s.panel.add_covariance(i % 7 == 0 ? 0.01 : 0.0);
  s.health_bits = 0xA0;  // application flags; bits 0-2 carry mission.failsafe
  s.mission.set_failsafe("stop and hold station");
  return s;
}

hw::UsblFix sample_fix() {
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(2000.125);
  f.set_transponder_id(3);
  f.set_role(hw::TRANSPONDER_PANEL);
  f.mutable_p_w_m()->set_x(100.0);
  f.mutable_p_w_m()->set_y(-50.0);
  f.mutable_p_w_m()->set_z(30.0);
  f.set_sigma_m(0.5);
  return f;
}

cmd::Command sample_command() {
  cmd::Command c;
  c.set_issuer("operator");
  c.set_sequence(7);
  c.set_issued_s(500.0);
  c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(1.0);
  c.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
  return c;
}

cmd::Ack sample_ack() {
  cmd::Ack a;
  a.set_issuer("operator");
  a.set_sequence(7);
  a.set_result(cmd::RESULT_IN_PROGRESS);
  a.set_progress(0.5f);
  a.mutable_header()->set_stamp_s(501.0);
  return a;
}

}  // namespace

// Golden bytes pin the wire format; a change here is a format change (bump kFormatVersion).
TEST(AcousticCodec, GoldenBytes) {
  Bytes b;
  ASSERT_EQ(encode_status(sample_status(), &b), CodecStatus::kOk);
  // Health byte 0xA2 (flags 0xA0, failsafe code 2: "stop and hold station") and 2 pad bits.
  EXPECT_EQ(hex(b), "12000f433a2c2f080a8134a01f47fdf84382510480c81ff60113005c0a88");
  ASSERT_EQ(encode_usbl_fix(sample_fix(), &b), CodecStatus::kOk);
  EXPECT_EQ(hex(b), "22001e84fd03a0fa07e0c0514028");
  // Sequence 7, issuer 1, action 7 (heading prior: yaw 0xa8c, sigma 0x14), issued 500.0 s.
  ASSERT_EQ(encode_command(sample_command(), kIssuers, &b), CodecStatus::kOk);
  EXPECT_EQ(hex(b), "3200717a8c14001388");
  ASSERT_EQ(encode_ack(sample_ack(), kIssuers, &b), CodecStatus::kOk);
  EXPECT_EQ(hex(b), "4200714800027240");
}

// Bodies; on the air each is followed by its 12-byte seal (auth.hpp).
TEST(AcousticCodec, FrameSizesWithinTheLinkBudget) {
  EXPECT_LE(kStatusBytes, 32u);
  EXPECT_LE(kUsblFixBytes, 16u);
  EXPECT_LE(kCommandBytes, 9u);
  EXPECT_LE(kAckBytes, 8u);
  Bytes b;
  ASSERT_EQ(encode_status(sample_status(), &b), CodecStatus::kOk);
  EXPECT_EQ(b.size(), kStatusBytes);
  ASSERT_EQ(encode_usbl_fix(sample_fix(), &b), CodecStatus::kOk);
  EXPECT_EQ(b.size(), kUsblFixBytes);
  ASSERT_EQ(encode_command(sample_command(), kIssuers, &b), CodecStatus::kOk);
  EXPECT_EQ(b.size(), kCommandBytes);
  ASSERT_EQ(encode_ack(sample_ack(), kIssuers, &b), CodecStatus::kOk);
  EXPECT_EQ(b.size(), kAckBytes);
}

TEST(AcousticCodec, StatusRoundTripAtTheEdges) {
  for (double sign : {-1.0, 1.0}) {
    VehicleStatus s = sample_status();
    s.mission.set_phase(sign < 0 ? telemetry::PHASE_UNSPECIFIED : telemetry::PHASE_RUNNING);
    s.mission.set_paused(true);
    s.mission.set_waiting_for_step(true);
    s.nav.mutable_p_w_b_m()->set_x(sign < 0 ? -3276.8 : 3276.775);  // field ends
    s.nav.mutable_p_w_b_m()->set_y(sign * 3200.0);
    s.nav.mutable_p_w_b_m()->set_z(sign < 0 ? -100.0 : 1538.375);
    s.nav.set_yaw_rad(sign * 3.14159);
    s.panel.mutable_p_w_p_m()->set_x(sign * 1000.0125);
    s.mission.set_mission_time_s(sign < 0 ? 0.0 : 65535.0);
    s.mission.set_time_in_phase_s(sign < 0 ? 0.0 : 4095.0);
    s.mission.set_phase_attempt(sign < 0 ? 0 : 15);
    Bytes b;
    ASSERT_EQ(encode_status(s, &b), CodecStatus::kOk);
    VehicleStatus d;
    ASSERT_EQ(decode_status(b, 1000.0, &d), CodecStatus::kOk);
    EXPECT_EQ(d.mission.phase(), s.mission.phase());
    EXPECT_TRUE(d.mission.paused());
    EXPECT_TRUE(d.mission.waiting_for_step());
    EXPECT_TRUE(d.mission.step_mode());
    EXPECT_NEAR(d.nav.p_w_b_m().x(), s.nav.p_w_b_m().x(), 0.0125 + 1e-9);
    EXPECT_NEAR(d.nav.p_w_b_m().y(), s.nav.p_w_b_m().y(), 0.0125 + 1e-9);
    EXPECT_NEAR(d.nav.p_w_b_m().z(), s.nav.p_w_b_m().z(), 0.0125 + 1e-9);
    EXPECT_NEAR(std::remainder(d.nav.yaw_rad() - s.nav.yaw_rad(), 2 * M_PI), 0.0,
                M_PI / 1024 + 1e-9);
    EXPECT_NEAR(d.panel.p_w_p_m().x(), s.panel.p_w_p_m().x(), 0.0125 + 1e-9);
    EXPECT_DOUBLE_EQ(d.mission.mission_time_s(), s.mission.mission_time_s());
    EXPECT_DOUBLE_EQ(d.mission.time_in_phase_s(), s.mission.time_in_phase_s());
    EXPECT_EQ(d.mission.phase_attempt(), s.mission.phase_attempt());
    EXPECT_NEAR(d.nav.header().stamp_s(), 1000.25, 1e-6);
    EXPECT_EQ(d.nav.header().seq(), 300u % 256u);
    EXPECT_NEAR(std::sqrt(d.nav.covariance(0)), 0.2, 0.025 + 1e-9);
    EXPECT_NEAR(std::sqrt(d.panel.covariance(0)), 0.1, 0.025 + 1e-9);
    EXPECT_EQ(d.health_bits, 0xA0);  // the flags; the code (kStopAndHold) is mission.failsafe
    Bytes again;
    EXPECT_EQ(encode_status(d, &again), CodecStatus::kOk);  // what decodes encodes again
    EXPECT_EQ(again, b);
    EXPECT_EQ(d.mission.failsafe(), "stop and hold station");
  }
}

TEST(AcousticCodec, StatusSaturatesBeyondItsRangeAndRejectsNaN) {
  VehicleStatus s = sample_status();
  s.nav.mutable_p_w_b_m()->set_x(1e6);
  s.nav.mutable_p_w_b_m()->set_z(-1e6);
  s.mission.set_mission_time_s(1e9);
  s.nav.clear_covariance();  // unknown sigma -> the field's maximum
  Bytes b;
  ASSERT_EQ(encode_status(s, &b), CodecStatus::kOk);
  VehicleStatus d;
  ASSERT_EQ(decode_status(b, 0.0, &d), CodecStatus::kOk);
  EXPECT_NEAR(d.nav.p_w_b_m().x(), -3276.8 + 262143 * 0.025, 1e-6);
  EXPECT_NEAR(d.nav.p_w_b_m().z(), -100.0, 1e-9);
  EXPECT_DOUBLE_EQ(d.mission.mission_time_s(), 65535.0);
  EXPECT_NEAR(std::sqrt(d.nav.covariance(0)), 12.75, 1e-9);
  s.nav.set_yaw_rad(std::nan(""));
  EXPECT_EQ(encode_status(s, &b), CodecStatus::kOutOfRange);
}

// A console on the acoustic link alone must know that a hold can end only in an abort (a
// vehicle restarted in a tool operation), as one on the tether does.
TEST(AcousticCodec, StatusCarriesResumeBlocked) {
  for (bool blocked : {false, true}) {
    VehicleStatus s = sample_status();
    s.mission.set_resume_blocked(blocked ? "restarted in VALVE_TURN with the arm out" : "");
    Bytes b;
    ASSERT_EQ(encode_status(s, &b), CodecStatus::kOk);
    VehicleStatus d;
    ASSERT_EQ(decode_status(b, 1000.0, &d), CodecStatus::kOk);
    EXPECT_EQ(d.mission.resume_blocked(), blocked ? kResumeBlockedAcoustic : "");
    EXPECT_EQ(d.health_bits, 0xA0) << "application flags kept apart";
    Bytes again;
    ASSERT_EQ(encode_status(d, &again), CodecStatus::kOk);
    EXPECT_EQ(again, b);
  }
  VehicleStatus s = sample_status();
  s.health_bits = kResumeBlockedBit;  // an application flag in the mission's bit: refused
  Bytes b;
  EXPECT_EQ(encode_status(s, &b), CodecStatus::kBadValue);
}

// A console on the acoustic link alone must see the failsafe, not only "paused".
TEST(AcousticCodec, StatusCarriesEveryFailsafeActionAndRejectsUnknownOnes) {
  for (int code = 0; code < kFailsafeActionCount; ++code) {
    VehicleStatus s = sample_status();
    const auto a = static_cast<FailsafeAction>(code);
    s.mission.set_failsafe(a == FailsafeAction::kNone ? "" : to_string(a));
    Bytes b;
    ASSERT_EQ(encode_status(s, &b), CodecStatus::kOk) << code;
    VehicleStatus d;
    ASSERT_EQ(decode_status(b, 1000.0, &d), CodecStatus::kOk) << code;
    EXPECT_EQ(d.mission.failsafe(), s.mission.failsafe()) << code;
    EXPECT_EQ(d.health_bits & ~kFailsafeMask, 0xA0) << "application flags kept";
  }
  VehicleStatus s = sample_status();
  Bytes b, untouched{1, 2, 3};
  b = untouched;
  s.mission.set_failsafe("swim home");  // no code for it: refused, not silently dropped
  EXPECT_EQ(encode_status(s, &b), CodecStatus::kBadValue);
  EXPECT_EQ(b, untouched);
  s = sample_status();
  s.health_bits = 0x01;  // flags in the failsafe's bits
  EXPECT_EQ(encode_status(s, &b), CodecStatus::kBadValue);
  // A frame with codes 5..7 (none defined) is rejected at decode.
  ASSERT_EQ(encode_status(sample_status(), &b), CodecStatus::kOk);
  for (std::uint8_t code = kFailsafeActionCount; code <= kFailsafeMask; ++code) {
    Bytes bad = b;
    // The health byte ends 2 bits before the frame's end: its low 3 bits straddle the last
    // two bytes.
    const unsigned bits = static_cast<unsigned>(bad.size()) * 8 - 2;  // end of the health byte
    for (unsigned k = 0; k < 3; ++k) {
      const unsigned bit = bits - 1 - k;  // k-th least significant bit of the health byte
      const std::uint8_t mask = static_cast<std::uint8_t>(0x80u >> (bit % 8));
      if ((code >> k) & 1u)
        bad[bit / 8] = static_cast<std::uint8_t>(bad[bit / 8] | mask);
      else
        bad[bit / 8] = static_cast<std::uint8_t>(bad[bit / 8] & ~mask);
    }
    VehicleStatus d;
    EXPECT_EQ(decode_status(bad, 1000.0, &d), CodecStatus::kBadValue) << int(code);
  }
}

TEST(AcousticCodec, UsblFixRoundTripAndRejection) {
  for (double sign : {-1.0, 1.0}) {
    hw::UsblFix f = sample_fix();
    f.set_transponder_id(sign < 0 ? 0 : 255);
    f.set_role(sign < 0 ? hw::TRANSPONDER_VEHICLE : hw::TRANSPONDER_PANEL);
    f.mutable_p_w_m()->set_x(sign < 0 ? -3276.8 : 3276.775);  // field ends
    f.mutable_p_w_m()->set_y(sign < 0 ? 3276.775 : -3276.8);
    f.mutable_p_w_m()->set_z(sign < 0 ? -100.0 : 1538.375);
    f.set_sigma_m(sign < 0 ? 0.0 : 12.75);
    Bytes b;
    ASSERT_EQ(encode_usbl_fix(f, &b), CodecStatus::kOk);
    hw::UsblFix d;
    ASSERT_EQ(decode_usbl_fix(b, 2000.0, &d), CodecStatus::kOk);
    EXPECT_EQ(d.transponder_id(), f.transponder_id());
    EXPECT_EQ(d.role(), f.role());
    EXPECT_NEAR(d.p_w_m().x(), f.p_w_m().x(), 0.0125 + 1e-9);
    EXPECT_NEAR(d.p_w_m().y(), f.p_w_m().y(), 0.0125 + 1e-9);
    EXPECT_NEAR(d.p_w_m().z(), f.p_w_m().z(), 0.0125 + 1e-9);
    EXPECT_NEAR(d.sigma_m(), f.sigma_m(), 0.025 + 1e-9);
    EXPECT_NEAR(d.header().stamp_s(), 2000.125, 1e-6);
  }
  hw::UsblFix f = sample_fix();
  Bytes b;
  f.mutable_p_w_m()->set_x(4000.0);  // a fix is never saturated: it would mislead the EKF
  EXPECT_EQ(encode_usbl_fix(f, &b), CodecStatus::kOutOfRange);
  f = sample_fix();
  f.set_sigma_m(20.0);
  EXPECT_EQ(encode_usbl_fix(f, &b), CodecStatus::kOutOfRange);
  f = sample_fix();
  f.set_transponder_id(256);
  EXPECT_EQ(encode_usbl_fix(f, &b), CodecStatus::kOutOfRange);
}

TEST(AcousticCodec, CommandRoundTripForEveryAction) {
  std::vector<cmd::Command> cs(9);
  cs[0].mutable_start();
  cs[1].mutable_abort();
  cs[2].mutable_pause();
  cs[3].mutable_resume();
  cs[4].mutable_step();
  cs[5].mutable_set_step_mode()->set_enabled(true);
  cs[6].mutable_set_step_mode()->set_enabled(false);
  cs[7].mutable_set_panel_heading_prior()->set_yaw_w_p_rad(-3.1);
  cs[7].mutable_set_panel_heading_prior()->set_sigma_rad(1.275);
  cs[8].mutable_ping();
  for (std::size_t i = 0; i < cs.size(); ++i) {
    auto& c = cs[i];
    c.set_issuer(i % 2 ? "gateway" : "operator");
    c.set_sequence(static_cast<std::uint32_t>(i == 8 ? 4095 : i));
    c.set_issued_s(1e6 + 0.1 * static_cast<double>(i));
    Bytes b;
    ASSERT_EQ(encode_command(c, kIssuers, &b), CodecStatus::kOk) << i;
    cmd::Command d;
    ASSERT_EQ(decode_command(b, kIssuers, 1e6, &d), CodecStatus::kOk) << i;
    EXPECT_EQ(d.action_case(), c.action_case());
    EXPECT_EQ(d.issuer(), c.issuer());
    EXPECT_EQ(d.sequence(), c.sequence());
    EXPECT_NEAR(d.issued_s(), c.issued_s(), 0.05 + 1e-6);
    if (c.has_set_step_mode()) {
      EXPECT_EQ(d.set_step_mode().enabled(), c.set_step_mode().enabled());
    }
    if (c.has_set_panel_heading_prior()) {
      EXPECT_NEAR(d.set_panel_heading_prior().yaw_w_p_rad(), -3.1, M_PI / 4096 + 1e-9);
      EXPECT_NEAR(d.set_panel_heading_prior().sigma_rad(), 1.275, 1e-9);
    }
  }
  cmd::Command c = sample_command();
  Bytes b;
  c.set_issued_s(std::nan(""));
  EXPECT_EQ(encode_command(c, kIssuers, &b), CodecStatus::kOutOfRange);
  c = sample_command();
  c.set_issuer("stranger");
  EXPECT_EQ(encode_command(c, kIssuers, &b), CodecStatus::kUnknownIssuer);
  c = sample_command();
  c.mutable_set_panel_heading_prior()->set_sigma_rad(2.0);
  EXPECT_EQ(encode_command(c, kIssuers, &b), CodecStatus::kOutOfRange);
  c.clear_action();
  EXPECT_EQ(encode_command(c, kIssuers, &b), CodecStatus::kOutOfRange);
  // Parameters where the action has none, and an action code no command has.
  ASSERT_EQ(encode_command(sample_command(), kIssuers, &b), CodecStatus::kOk);
  Bytes pause_with_params = b;
  pause_with_params[3] = static_cast<std::uint8_t>((pause_with_params[3] & 0x0F) | 0x30);
  cmd::Command d;
  EXPECT_EQ(decode_command(pause_with_params, kIssuers, 500.0, &d), CodecStatus::kBadValue);
  Bytes unknown_action = b;
  unknown_action[3] = static_cast<std::uint8_t>((unknown_action[3] & 0x0F) | 0xF0);
  EXPECT_EQ(decode_command(unknown_action, kIssuers, 500.0, &d), CodecStatus::kBadValue);
}

TEST(AcousticCodec, AckRoundTripAtTheEdges) {
  for (auto r : {cmd::RESULT_UNSPECIFIED, cmd::RESULT_DONE, cmd::RESULT_DENIED}) {
    cmd::Ack a = sample_ack();
    a.set_result(r);
    a.set_sequence(r == cmd::RESULT_DONE ? 4095 : 0);
    a.set_duplicate(r == cmd::RESULT_DONE);
    a.set_progress(r == cmd::RESULT_DONE ? 1.0f : 0.0f);
    Bytes b;
    ASSERT_EQ(encode_ack(a, kIssuers, &b), CodecStatus::kOk);
    cmd::Ack d;
    ASSERT_EQ(decode_ack(b, kIssuers, 501.0, &d), CodecStatus::kOk);
    EXPECT_EQ(d.result(), r);
    EXPECT_EQ(d.sequence(), a.sequence());
    EXPECT_EQ(d.duplicate(), a.duplicate());
    EXPECT_EQ(d.issuer(), "operator");
    EXPECT_NEAR(d.progress(), a.progress(), 1e-6);
    EXPECT_NEAR(d.header().stamp_s(), 501.0, 0.05 + 1e-6);
    EXPECT_EQ(d.reason().empty(), r == cmd::RESULT_DONE);
  }
}

TEST(AcousticCodec, DecodersRejectWrongLengthTypeAndVersion) {
  Bytes b;
  ASSERT_EQ(encode_usbl_fix(sample_fix(), &b), CodecStatus::kOk);
  hw::UsblFix f;
  EXPECT_EQ(decode_usbl_fix({}, 0, &f), CodecStatus::kTooShort);
  EXPECT_EQ(decode_usbl_fix(Bytes(b.begin(), b.end() - 1), 0, &f), CodecStatus::kTooShort);
  Bytes longer = b;
  longer.push_back(0);
  EXPECT_EQ(decode_usbl_fix(longer, 0, &f), CodecStatus::kTooLong);
  Bytes wrong_version = b;
  wrong_version[0] = static_cast<std::uint8_t>((wrong_version[0] & 0xF0) | 1);  // the old one
  EXPECT_EQ(decode_usbl_fix(wrong_version, 0, &f), CodecStatus::kBadVersion);
  VehicleStatus s;
  EXPECT_EQ(decode_status(b, 0, &s), CodecStatus::kBadType);
  Bytes bad_pad = b;
  bad_pad.back() = static_cast<std::uint8_t>(bad_pad.back() | 1);
  EXPECT_EQ(decode_usbl_fix(bad_pad, 0, &f), CodecStatus::kBadValue);
  Bytes bad_role = b;  // role sits in bits 48..49: 3 is not a TransponderRole
  bad_role[6] = static_cast<std::uint8_t>(bad_role[6] | 0xC0);
  EXPECT_EQ(decode_usbl_fix(bad_role, 0, &f), CodecStatus::kBadValue);
}

// Bounded random mutation of every decoder: flips, truncation, extension and random bytes.
// Each must return a status, never crash or read out of bounds (run under ASan in build-asan).
TEST(AcousticCodec, DecodersSurviveRandomMutation) {
  std::mt19937_64 rng(20261212);
  Bytes frames[4];
  ASSERT_EQ(encode_status(sample_status(), &frames[0]), CodecStatus::kOk);
  ASSERT_EQ(encode_usbl_fix(sample_fix(), &frames[1]), CodecStatus::kOk);
  ASSERT_EQ(encode_command(sample_command(), kIssuers, &frames[2]), CodecStatus::kOk);
  ASSERT_EQ(encode_ack(sample_ack(), kIssuers, &frames[3]), CodecStatus::kOk);
  int ok = 0;
  int rejected = 0;
  for (int i = 0; i < 100000; ++i) {
    Bytes m = frames[rng() % 4];
    switch (rng() % 4) {
      case 0:
        for (int k = 1 + static_cast<int>(rng() % 3); k > 0; --k)
          m[rng() % m.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        break;
      case 1:
        m.resize(rng() % (m.size() + 1));
        break;
      case 2:
        m.push_back(static_cast<std::uint8_t>(rng()));
        break;
      default:
        m.resize(rng() % 40);
        for (auto& x : m)
          x = static_cast<std::uint8_t>(rng());
    }
    VehicleStatus s;
    hw::UsblFix f;
    cmd::Command c;
    cmd::Ack a;
    const CodecStatus st[4] = {decode_status(m, 0, &s), decode_usbl_fix(m, 0, &f),
                               decode_command(m, kIssuers, 0, &c), decode_ack(m, kIssuers, 0, &a)};
    for (auto x : st)
      (x == CodecStatus::kOk ? ok : rejected)++;
  }
  // Most mutations are caught (type/length/domain); surviving ones are valid frames (the
  // seal, not the codec, refuses a changed byte: AcousticAuth.*).
  EXPECT_GT(rejected, 300000);
  EXPECT_GT(ok, 100);
}
