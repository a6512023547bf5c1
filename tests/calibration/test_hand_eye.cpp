// The off-line hand-eye calibrator's reading of a recording: homing replayed on the recorded
// joints and currents, the still, unloaded poses it takes stereo pairs at, and the errors that
// name what a recording lacks. The fit itself on rendered images: test_hand_eye_sim.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/hand_eye.hpp"
#include "triton/config.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;
using triton::arm::JointVec;

namespace {

struct Configs {
  triton::config::HandEyeCalibrationConfig cfg;
  triton::config::ArmConfig arm;
  triton::config::MarkerDetectorConfig marker;
  triton::perception::StereoModel stereo;
  Configs() {
    const std::string root = triton::test::source_dir();
    cfg = triton::config::load<triton::config::HandEyeCalibrationConfig>(
        root + "/config/calibration/hand_eye.pbtxt");
    arm = triton::config::load<triton::config::ArmConfig>(root + "/config/vehicle/arm/arm.pbtxt");
    marker = triton::config::load<triton::config::MarkerDetectorConfig>(
        root + "/config/vehicle/perception/marker_detector.pbtxt");
    stereo = triton::perception::load_stereo_yaml(root + "/config/vehicle/stereo_camera.yaml");
  }
  tc::HandEyeCalibrator make() const { return tc::HandEyeCalibrator(cfg, arm, marker, stereo); }
};

// A recorded arm at 20 Hz: readings with an unknown encoder zero, rates and currents.
struct RecordedArm {
  double t_s = 0;
  JointVec q_true = JointVec::Zero();
  JointVec enc_zero{0.3, 0.45, -2.0, 0.3};  // true - reading
  void emit(tc::HandEyeCalibrator* cal, const JointVec& rate, const JointVec& current) {
    triton::hw::ArmJointState s;
    s.mutable_header()->set_stamp_s(t_s);
    triton::hw::ArmMotorCurrents c;
    c.mutable_header()->set_stamp_s(t_s);
    for (int j = 0; j < 4; ++j) {
      s.add_position_rad(q_true(j) - enc_zero(j));
      s.add_velocity_radps(rate(j));
      c.add_current_a(current(j));
    }
    cal->add(c);
    cal->add(s);
  }
  // Every joint driven to its homing limit (the arm's config), stalling there with 2 A.
  void home(tc::HandEyeCalibrator* cal, const triton::config::ArmConfig& arm) {
    for (int k = 0; k < 200; ++k, t_s += 0.05) {
      JointVec rate = JointVec::Zero(), current = JointVec::Constant(0.3);
      for (int j = 0; j < 4; ++j) {
        const auto& jc = arm.joint(j);
        const double limit = jc.home_to_max() ? jc.max_rad() : jc.min_rad();
        const double step = 0.4 * 0.05 * (limit > q_true(j) ? 1 : -1);
        if (std::abs(limit - q_true(j)) > std::abs(step)) {
          q_true(j) += step;
          rate(j) = step / 0.05;
        } else {
          q_true(j) = limit;
          current(j) = 2.0;
        }
      }
      emit(cal, rate, current);
    }
  }
  // A joint move to q, then still there for still_s with the given current.
  void pose(tc::HandEyeCalibrator* cal, const JointVec& q, double still_s, double current_a) {
    const JointVec dq = q - q_true;
    const int n = 20;
    for (int k = 0; k < n; ++k, t_s += 0.05) {
      q_true += dq / n;
      emit(cal, dq / (n * 0.05), JointVec::Constant(0.3));
    }
    for (double s = 0; s < still_s; s += 0.05, t_s += 0.05)
      emit(cal, JointVec::Zero(), JointVec::Constant(current_a));
  }
};

TEST(HandEyeCalibrator, ConfigErrorsNameTheField) {
  Configs s;
  s.cfg.set_min_poses(2);
  try {
    s.make();
    FAIL() << "accepted min_poses 2";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_poses"), std::string::npos) << e.what();
  }
  s.cfg.set_min_poses(6);
  s.cfg.set_still_speed_radps(0);
  EXPECT_THROW(s.make(), std::invalid_argument);
}

TEST(HandEyeCalibrator, ARecordingWithoutTheArmSaysSo) {
  Configs s;
  auto cal = s.make();
  try {
    cal.calibrate();
    FAIL();
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("no arm joint readings"), std::string::npos) << e.what();
  }
  // Readings, but the arm never moves: nothing to replay homing on.
  RecordedArm arm;
  for (int k = 0; k < 40; ++k, arm.t_s += 0.05)
    arm.emit(&cal, JointVec::Zero(), JointVec::Constant(0.1));
  try {
    cal.calibrate();
    FAIL();
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("never moves"), std::string::npos) << e.what();
  }
}

TEST(HandEyeCalibrator, HomingWithoutCurrentsDoesNotFinish) {
  Configs s;
  auto cal = s.make();
  RecordedArm arm;
  // The joints move and stop at their limits, but the currents were not recorded.
  for (int k = 0; k < 100; ++k, arm.t_s += 0.05) {
    triton::hw::ArmJointState st;
    st.mutable_header()->set_stamp_s(arm.t_s);
    for (int j = 0; j < 4; ++j) {
      st.add_position_rad(0.01 * k);
      st.add_velocity_radps(k < 60 ? 0.2 : 0.0);
    }
    cal.add(st);
  }
  EXPECT_FALSE(cal.wants_pair(arm.t_s));
  try {
    cal.calibrate();
    FAIL();
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("hw.arm_currents missing"), std::string::npos) << e.what();
  }
}

TEST(HandEyeCalibrator, TakesPairsAtStillUnloadedPosesAfterHoming) {
  Configs s;
  auto cal = s.make();
  RecordedArm arm;
  arm.q_true = JointVec(0.1, -0.3, -1.0, 0.0);
  arm.emit(&cal, JointVec::Zero(), JointVec::Constant(0.1));
  arm.t_s += 0.05;
  EXPECT_FALSE(cal.wants_pair(arm.t_s)) << "before homing";
  arm.home(&cal, s.arm);
  // At the limits with the stall current: loaded, not a pose.
  EXPECT_FALSE(cal.wants_pair(arm.t_s)) << "stalled at the homing limits";
  // A pose: still, unloaded, wanted once settled.
  const JointVec q1(0.2, -0.4, -1.2, 0.0);
  arm.pose(&cal, q1, 0.1, 0.3);
  EXPECT_FALSE(cal.wants_pair(arm.t_s)) << "within settle_s";
  arm.pose(&cal, q1, 0.5, 0.3);
  EXPECT_TRUE(cal.wants_pair(arm.t_s));
  // A pair without the marker (a grey image) gives no sample and is counted.
  const cv::Mat grey(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_FALSE(cal.add_pair(arm.t_s, grey, grey));
  EXPECT_EQ(cal.pairs_offered(), 1);
  EXPECT_EQ(cal.pairs_without_marker(), 1);
  // Pressing (the touch-off's stall current): not a free pose.
  arm.pose(&cal, JointVec(0.3, -0.5, -1.3, 0.0), 1.0, 1.2);
  EXPECT_FALSE(cal.wants_pair(arm.t_s)) << "loaded";
  // Moving: no pair.
  triton::hw::ArmJointState moving;
  moving.mutable_header()->set_stamp_s(arm.t_s);
  for (int j = 0; j < 4; ++j) {
    moving.add_position_rad(0);
    moving.add_velocity_radps(0.3);
  }
  cal.add(moving);
  EXPECT_FALSE(cal.wants_pair(arm.t_s + 1.0)) << "moving";
  // Homed, poses held, but no pose gave the marker: the error names the counts and the bound.
  try {
    cal.calibrate();
    FAIL();
  } catch (const tc::CalibrationError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("has 0 still poses with the gripper marker"), std::string::npos) << w;
    EXPECT_NE(w.find("min_poses is 6"), std::string::npos) << w;
  }
}

TEST(HandEyeCalibrator, AFileRoundTrips) {
  tc::HandEyeResult r;
  r.T_a_c.translation() = Eigen::Vector3d(0.35, -0.05, 0.06);
  r.T_a_c.linear() = (Eigen::AngleAxisd(1.56, Eigen::Vector3d::UnitZ()) *
                      Eigen::AngleAxisd(-0.27, Eigen::Vector3d::UnitX()))
                         .toRotationMatrix();
  r.homing_zero_rad = JointVec(0.3, 0.45, -2.0, 0.3);
  r.joint_offset_rad = JointVec(0, 0.0015, 0.0126, 0);
  r.length_correction_m = Eigen::Vector3d(0.0018, -0.0043, -0.0022);
  r.rms_m = 0.00075;
  r.samples = 52;
  r.poses = 17;
  const auto back = tc::hand_eye_of(tc::hand_eye_message(r));
  EXPECT_LT((back.T_a_c.matrix() - r.T_a_c.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.homing_zero_rad, r.homing_zero_rad);
  EXPECT_EQ(back.joint_offset_rad, r.joint_offset_rad);
  EXPECT_EQ(back.length_correction_m, r.length_correction_m);
  EXPECT_EQ(back.samples, 52);
  EXPECT_EQ(back.poses, 17);
}

}  // namespace
