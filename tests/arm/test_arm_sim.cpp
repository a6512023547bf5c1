// Homing and visual servoing against the simulator's arm: relative
// encoders with an unknown zero, limit currents, miscalibrated limits and
// links, the gripper marker in the rendered stereo frames. Truth is used only
// to score.
#include <gtest/gtest.h>

#include <cmath>

#include "triton/arm/arm.hpp"
#include "triton/config.hpp"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton_test_manip_sim.hpp"

namespace ta = triton::arm;
namespace ts = triton::sim;
namespace tp = triton::perception;
using namespace triton::perception::testing;

namespace {

triton::config::ArmConfig arm_cfg() {
  return triton::config::load<triton::config::ArmConfig>(triton::test::source_dir() +
                                                         "/config/vehicle/arm/arm.pbtxt");
}

// The vehicle's view of the arm: last joint reading and currents.
struct ArmIo {
  ta::JointVec reading = ta::JointVec::Zero(), current = ta::JointVec::Zero();
  std::optional<cv::Mat> left, right;
  void take(const ts::SensorOutputs& out) {
    if (!out.arm_state.empty()) {
      for (int j = 0; j < ta::kJoints; ++j) {
        reading(j) = out.arm_state.back().position_rad(j);
      }
    }
    if (!out.arm_currents.empty()) {
      for (int j = 0; j < ta::kJoints; ++j) {
        current(j) = out.arm_currents.back().current_a(j);
      }
    }
    left.reset();
    right.reset();
    for (const auto& im : out.images) {
      const cv::Mat m = cv::Mat(static_cast<int>(im.height_px()), static_cast<int>(im.width_px()),
                                CV_8UC3, const_cast<char*>(im.data().data()), im.step_bytes())
                            .clone();
      if (im.camera_id() == triton::common::CAMERA_STEREO_LEFT) {
        left = m;
      } else if (im.camera_id() == triton::common::CAMERA_STEREO_RIGHT) {
        right = m;
      }
    }
  }
};

void command(ts::Simulator& sim, const ta::JointVec& qdot) {
  triton::hw::ArmJointVelocityCommand c;
  for (int j = 0; j < ta::kJoints; ++j) {
    c.add_qdot_radps(qdot(j));
  }
  sim.set_arm_velocity(c);
}

ta::JointVec true_q(const ts::Simulator& sim) {
  const auto& q = sim.arm().q();
  return ta::JointVec(q[0], q[1], q[2], q[3]);
}

triton::config::SimConfig arm_scenario(bool stereo) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(stereo);
  return cfg;
}

// Home the arm; returns the zero (q = reading + zero).
ta::JointVec home(ts::Simulator& sim, ArmIo& io, const triton::config::ArmConfig& acfg,
                  double* took_s) {
  ta::Homing h(acfg);
  h.start(sim.time_s());
  const double t0 = sim.time_s();
  for (int i = 0; i < 1000 && h.state() == ta::Homing::State::kRunning; ++i) {
    io.take(sim.step(0.05));
    command(sim, h.update(io.reading, io.current, sim.time_s()).qdot_radps);
  }
  *took_s = sim.time_s() - t0;
  EXPECT_EQ(h.state(), ta::Homing::State::kDone);
  command(sim, ta::JointVec::Zero());
  return h.zero();
}

void move_joints(ts::Simulator& sim, ArmIo& io, const ta::Controller& ctl, const ta::JointVec& zero,
                 const ta::JointVec& offset, const ta::JointVec& target) {
  for (int i = 0; i < 600; ++i) {
    const auto o = ctl.joint_move(io.reading + zero + offset, target, 0.002);
    if (o.reached) {
      break;
    }
    command(sim, o.qdot_radps);
    io.take(sim.step(0.05));
  }
  command(sim, ta::JointVec::Zero());
  io.take(sim.step(0.1));
}

}  // namespace

TEST(ArmSim, NominalKinematicsMatchTheSimulatorsNominalGeometry) {
  auto cfg = arm_scenario(false);
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 1);
  const ta::Kinematics kin(arm_cfg());
  const auto& g = sim.arm().nominal_geometry();
  for (double a : {-0.5, 0.0, 0.6}) {
    const ta::JointVec q(a, -0.4 + a, -1.2 - a, 2 * a);
    const ts::Pose Ts = g.T_b_a * g.fk({q(0), q(1), q(2), q(3)});
    const Eigen::Isometry3d Tv = kin.T_b_a() * kin.fk(q);
    EXPECT_LT((Ts.matrix() - Tv.matrix()).norm(), 1e-12);
  }
}

TEST(ArmSim, HomingFindsTheTrueZerosByTheLimitCurrent) {
  const auto acfg = arm_cfg();
  for (uint64_t seed : {3u, 8u}) {
    auto cfg = arm_scenario(false);
    ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), seed);
    ArmIo io;
    io.take(sim.step(0.05));
    const ta::JointVec before = (true_q(sim) - io.reading).cwiseAbs();
    EXPECT_GT(before.maxCoeff(), 0.3);  // relative encoders: zero unknown at power-up
    double took = 0;
    const ta::JointVec zero = home(sim, io, acfg, &took);
    const ta::JointVec err = true_q(sim) - (io.reading + zero);
    // What is left is the limit's own miscalibration, N(0, 0.01 rad), plus one encoder count.
    std::printf("seed %lu: homed in %.1f s, residual %.4f %.4f %.4f %.4f rad\n",
                static_cast<unsigned long>(seed), took, err(0), err(1), err(2), err(3));
    EXPECT_LT(err.cwiseAbs().maxCoeff(), 0.04);
    EXPECT_LT(took, acfg.homing_timeout_s());
  }
}

TEST(ArmSim, HomingTimesOutWhenTheCurrentNeverRises) {
  auto acfg = arm_cfg();
  acfg.set_homing_current_a(50);  // never reached
  acfg.set_homing_timeout_s(3);
  ta::Homing h(acfg);
  h.start(0);
  const ta::JointVec i = ta::JointVec::Constant(2.5);
  auto o = h.update(ta::JointVec::Zero(), i, 1.0);
  EXPECT_EQ(o.state, ta::Homing::State::kRunning);
  o = h.update(ta::JointVec::Zero(), i, 3.5);
  EXPECT_EQ(o.state, ta::Homing::State::kFailed);
  EXPECT_EQ(o.qdot_radps.norm(), 0.0);
}

// Calibrate T_a_c with the gripper marker, inject an encoder slip, and let
// the marker detections remove it; the offset is held while the marker is unseen.
TEST(ArmSim, VisualServoingRemovesAnInjectedOffsetAndHoldsItWhenUnseen) {
  const auto acfg = arm_cfg();
  auto cfg = arm_scenario(true);
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 5);
  place_docked(sim);
  const ta::Kinematics kin(acfg);
  const ta::Controller ctl(acfg, kin);
  ta::VisualServo servo(acfg, kin);
  const tp::MarkerDetector mdet(
      triton::config::load<triton::config::MarkerDetectorConfig>(
          triton::test::source_dir() + "/config/vehicle/perception/marker_detector.pbtxt"),
      tp::load_stereo_yaml(triton::test::source_dir() + "/config/vehicle/stereo_camera.yaml").left);
  ArmIo io;
  double took = 0;
  ta::JointVec zero = home(sim, io, acfg, &took);
  const auto stereo =
      tp::load_stereo_yaml(triton::test::source_dir() + "/config/vehicle/stereo_camera.yaml");
  // The gripper marker: orientation from the left image, centre triangulated in the pair.
  auto marker = [&]() -> std::optional<Eigen::Isometry3d> {
    if (!io.left || !io.right) {
      return std::nullopt;
    }
    const auto l = mdet.gripper(mdet.detect_configured(*io.left));
    const auto r = mdet.gripper(mdet.detect_configured(*io.right));
    if (!l || !r) {
      return std::nullopt;
    }
    Eigen::Isometry3d T = l->T_c_m;
    T.translation() = tp::MarkerDetector::triangulate_centre(stereo, *l, *r);
    return T;
  };
  const auto& poses = acfg.calibration_pose_rad();
  for (int k = 0; k + 3 < poses.size(); k += 4) {
    move_joints(sim, io, ctl, zero, servo.offset(),
                ta::JointVec(poses.Get(k), poses.Get(k + 1), poses.Get(k + 2), poses.Get(k + 3)));
    for (int i = 0; i < 20; ++i) {
      io.take(sim.step(0.05));
      if (const auto m = marker()) {
        servo.add_calibration(io.reading + zero, *m);
      }
    }
  }
  ASSERT_TRUE(servo.finish_calibration()) << servo.calibration_size();
  // T_a_c against the truth: the camera in the arm base (true base and camera mounting).
  const ts::Pose T_a_c_true =
      (sim.body().pose() * sim.arm().true_geometry().T_b_a).inverse() * sim.T_w_stereo_left();
  const double cal_err = (servo.T_a_c().translation() - T_a_c_true.translation()).norm();
  std::printf("T_a_c error %.1f mm, fit residual %.2f mm\n", cal_err * 1e3,
              servo.calibration_rms_m() * 1e3);
  // The detected gripper marker against its true position (true link lengths).
  {
    const auto m = marker();
    if (m) {
      const auto& tg = sim.arm().true_geometry();
      const Eigen::Vector3d p_true =
          sim.T_w_stereo_left().inverse() * (sim.body().pose() * tg.T_b_a * tg.fk(sim.arm().q()) *
                                             Eigen::Vector3d(-0.7 * tg.lt, 0, -0.046));
      std::printf("gripper marker in C: detected %.4f %.4f %.4f true %.4f %.4f %.4f\n",
                  m->translation().x(), m->translation().y(), m->translation().z(), p_true.x(),
                  p_true.y(), p_true.z());
    }
  }
  EXPECT_LT(cal_err, 0.03);

  // Encoder slip: the shoulder reads 0.04 rad high, the elbow 0.03 low.
  const ta::JointVec slip(0, 0.04, -0.03, 0);
  const ta::JointVec q_ref_err_before = true_q(sim) - (io.reading + zero);
  zero += slip;
  const ta::JointVec second(-0.4, -0.15, -1.85, 1.5708);
  move_joints(sim, io, ctl, zero, servo.offset(), second);
  int seen = 0;
  for (int i = 0; i < 60; ++i) {
    io.take(sim.step(0.05));
    if (servo.update(io.reading + zero, marker())) {
      ++seen;
    }
  }
  ASSERT_GT(seen, 5);
  const ta::JointVec corrected = servo.corrected(io.reading + zero);
  const ta::JointVec err = true_q(sim) - corrected;
  std::printf(
      "offset %.4f %.4f %.4f %.4f; corrected error %.4f %.4f %.4f (before slip %.4f %.4f "
      "%.4f)\n",
      servo.offset()(0), servo.offset()(1), servo.offset()(2), servo.offset()(3), err(0), err(1),
      err(2), q_ref_err_before(0), q_ref_err_before(1), q_ref_err_before(2));
  EXPECT_NEAR(servo.offset()(1), -0.04, 0.015);
  EXPECT_NEAR(servo.offset()(2), 0.03, 0.015);
  // The tip the vehicle believes in is near the true tip (true geometry), far better than without.
  const auto& g = sim.arm().true_geometry();
  const Eigen::Vector3d tip_true = g.fk(sim.arm().q()).translation();
  const double e_corr = (kin.fk(corrected).translation() - tip_true).norm();
  const double e_raw = (kin.fk(io.reading + zero).translation() - tip_true).norm();
  std::printf("tip error: corrected %.1f mm, uncorrected %.1f mm\n", e_corr * 1e3, e_raw * 1e3);
  EXPECT_LT(e_corr, 0.5 * e_raw);

  // Marker out of view (arm pointing down over the valve): the offset is held.
  const ta::JointVec held = servo.offset();
  move_joints(sim, io, ctl, zero, servo.offset(), ta::JointVec(0.0, -0.82, -0.75, 0.0));
  for (int i = 0; i < 20; ++i) {
    io.take(sim.step(0.05));
    servo.update(io.reading + zero, marker());
  }
  EXPECT_FALSE(marker().has_value());
  EXPECT_EQ((servo.offset() - held).norm(), 0.0);
}

// The touch-off on the simulator's touch pad: the closed jaws come down on it, the shelf pad
// stalls the arm, the currents rise, and the believed tip height there is the tool's error.
// The joint estimate is the truth and the kinematics the true links with the nominal tool, so
// the correction must be the simulator's whole tool-length error.
namespace {
struct TouchRun {
  ta::TouchOff::Output out;
  double true_tip_above_pad_m = 0;
  bool in_contact = false;
  double tool_error_m = 0;
  double lifted_m = 0;
};

Eigen::Vector3d pad_top(const triton::config::SimConfig& cfg) {
  const auto& pad = cfg.touch_pad().top_p_m();
  return Eigen::Vector3d(pad.x(), pad.y(), pad.z());
}

// The true links with the nominal tool: the tool's error is what a touch-off must find.
void with_true_links(const ts::ArmGeometry& tg, triton::config::ArmConfig* acfg) {
  acfg->set_shoulder_offset_m(tg.a1);
  acfg->set_upper_arm_m(tg.l2);
  acfg->set_forearm_m(tg.l3);
}

// Servo the true joints to a touch-off's hover point and stay there a moment.
void hover_at(ts::Simulator& sim, const ta::Controller& ctl, const ta::Waypoint& hover, ArmIo* io) {
  for (int i = 0; i < 800; ++i) {
    const auto o = ctl.update(true_q(sim), hover);
    if (o.reached && i > 60)
      break;
    command(sim, o.qdot_radps);
    io->take(sim.step(0.05));
  }
}

// The docked simulator and a touch-off on the true links with the nominal tool; T_a_p: the
// panel in the true arm base.
struct TouchRig {
  TouchRig(const triton::config::SimConfig& cfg, uint64_t seed)
      : sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), seed),
        acfg(docked_true_links(sim)),
        kin(acfg),
        ctl(acfg, kin),
        touch(acfg, kin),
        tool_error_m(sim.arm().true_geometry().lt - sim.arm().nominal_geometry().lt),
        T_a_p((sim.T_w_p().inverse() * sim.body().pose() * sim.arm().true_geometry().T_b_a)
                  .inverse()) {}
  static triton::config::ArmConfig docked_true_links(ts::Simulator& sim) {
    place_docked(sim);
    auto a = arm_cfg();
    with_true_links(sim.arm().true_geometry(), &a);
    return a;
  }
  ts::Simulator sim;
  const triton::config::ArmConfig acfg;
  const ta::Kinematics kin;
  const ta::Controller ctl;
  ta::TouchOff touch;
  const double tool_error_m;
  const ts::Pose T_a_p;
  ArmIo io;
};

// top_p: where the pad's top is believed (P).
// overtravel_m: the descent's depth below the believed top (negative: the config's).
TouchRun touch_pad(const triton::config::SimConfig& cfg, const Eigen::Vector3d& top_p,
                   double pad_offset_m, uint64_t seed, double overtravel_m = -1) {
  TouchRun run;
  TouchRig rig(cfg, seed);
  auto& [sim, acfg, kin, ctl, touch, tool_error_m, T_a_p, io] = rig;
  run.tool_error_m = tool_error_m;
  // The pad's top in A (the truth), told pad_offset_m higher than it is.
  const Eigen::Vector3d n_a = T_a_p.linear() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d p_a = T_a_p * top_p + pad_offset_m * n_a;
  triton::hw::GripperCommand close;
  close.set_action(triton::hw::GripperCommand::ACTION_CLOSE);
  sim.set_gripper(close);
  ta::Waypoint hover;
  hover.name = "touch_pre";
  hover.p_a = p_a + acfg.touch_hover_m() * n_a;
  hover.roll_rad = 0;
  hover_at(sim, ctl, hover, &io);
  touch.start(p_a, n_a, hover.roll_rad, overtravel_m);
  for (int i = 0; i < 800 && touch.state() == ta::TouchOff::State::kDescending; ++i) {
    run.out = touch.update(true_q(sim), io.current, sim.time_s());
    command(sim, run.out.qdot_radps);
    io.take(sim.step(0.05));
    run.in_contact = run.in_contact || sim.truth().tool_in_contact();
  }
  const Eigen::Vector3d tip_p = (sim.T_w_p().inverse() * sim.T_w_e()).translation();
  run.true_tip_above_pad_m = top_p.z() - tip_p.z();
  // Lift off: the pad only stops motion into it.
  const double z0 = tip_p.z();
  for (int i = 0; i < 100; ++i) {
    command(sim, ctl.update(true_q(sim), hover).qdot_radps);
    io.take(sim.step(0.05));
  }
  run.lifted_m = z0 - (sim.T_w_p().inverse() * sim.T_w_e()).translation().z();
  EXPECT_EQ(sim.collisions(), 0u);
  return run;
}
}  // namespace

TEST(ArmSim, TouchOffOnThePadMeasuresTheTool) {
  auto cfg = arm_scenario(false);
  ASSERT_TRUE(cfg.has_touch_pad());
  for (uint64_t seed : {3u, 5u}) {
    const TouchRun r = touch_pad(cfg, pad_top(cfg), 0.0, seed);
    std::printf(
        "seed %llu: %s; true tool error %.2f mm, tip %.2f mm above the pad, lifted %.1f mm\n",
        static_cast<unsigned long long>(seed), r.out.detail.c_str(), r.tool_error_m * 1e3,
        r.true_tip_above_pad_m * 1e3, r.lifted_m * 1e3);
    ASSERT_EQ(r.out.state, ta::TouchOff::State::kDone) << r.out.detail;
    EXPECT_TRUE(r.in_contact);
    EXPECT_NEAR(r.true_tip_above_pad_m, 0.0, 2e-4);  // the pad stopped the jaws on its top
    EXPECT_NEAR(r.out.correction_m, r.tool_error_m, 3e-4);
    EXPECT_GT(r.lifted_m, 0.02);
  }
}

TEST(ArmSim, TouchOffFailsWhenThePadIsNotWhereItIsBelieved) {
  auto cfg = arm_scenario(false);
  // Believed 2 cm higher than it is: the jaws meet it 2 cm below the believed top, past the
  // overtravel: no contact.
  const TouchRun low = touch_pad(cfg, pad_top(cfg), 0.02, 3);
  EXPECT_EQ(low.out.state, ta::TouchOff::State::kFailed);
  EXPECT_NE(low.out.detail.find("no contact within 15"), std::string::npos) << low.out.detail;
  // Believed 1.4 cm lower: a contact 14 mm above the surface believed, more than
  // touch_max_correction_m (12 mm).
  const TouchRun high = touch_pad(cfg, pad_top(cfg), -0.014, 3);
  EXPECT_EQ(high.out.state, ta::TouchOff::State::kFailed);
  EXPECT_NE(high.out.detail.find("touch_max_correction_m"), std::string::npos) << high.out.detail;
  // Believed 8 mm higher: found with the full overtravel (15 mm), not where the arm can only
  // descend 6 mm below the believed top (a pad at the edge of the workspace).
  const TouchRun found = touch_pad(cfg, pad_top(cfg), 0.008, 3);
  EXPECT_EQ(found.out.state, ta::TouchOff::State::kDone) << found.out.detail;
  const TouchRun shallow = touch_pad(cfg, pad_top(cfg), 0.008, 3, 0.006);
  EXPECT_EQ(shallow.out.state, ta::TouchOff::State::kFailed);
  EXPECT_NE(shallow.out.detail.find("no contact within 6"), std::string::npos)
      << shallow.out.detail;
  // No pad at all: no contact (the descent ends below the pad's place, or at a joint limit).
  const Eigen::Vector3d believed = pad_top(cfg);
  cfg.clear_touch_pad();
  const TouchRun none = touch_pad(cfg, believed, 0.0, 3);
  EXPECT_EQ(none.out.state, ta::TouchOff::State::kFailed) << none.out.detail;
  EXPECT_NE(none.out.detail.find("without a contact"), std::string::npos) << none.out.detail;
  EXPECT_FALSE(none.in_contact);
}

// The touch-off on the valve itself: the V tool, its notch along the crossbar, comes down on
// the simulator's handle, the tool's spring is pressed (the currents rise with it) until its
// stop holds the arm; the knee of the currents is where the tip met the cross. The joint
// estimate is the truth and the kinematics the true links with the nominal tool, so with the
// cross believed where it is the correction is the simulator's tool-length error, and a cross
// believed higher than it is is found that much lower.
namespace {
double acfg_travel() {
  return arm_cfg().touch_spring_travel_m();
}

TouchRun touch_valve(double cross_offset_m, uint64_t seed, double roll_extra_rad = 0) {
  TouchRun run;
  TouchRig rig(arm_scenario(false), seed);
  auto& [sim, acfg, kin, ctl, touch, tool_error_m, T_a_p, io] = rig;
  run.tool_error_m = tool_error_m;
  Eigen::Isometry3d T_p_v = Eigen::Isometry3d::Identity();
  T_p_v.translation() = sim.valve().cross_p();
  T_p_v.linear() =
      Eigen::AngleAxisd(sim.valve().angle_rad(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto plan = ta::GraspPlanner(acfg, kin).valve(Eigen::Isometry3d(T_a_p.matrix()) * T_p_v);
  EXPECT_GE(plan.size(), 2u);
  const Eigen::Vector3d n_a = T_a_p.linear() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d p_a = plan.at(1).p_a + cross_offset_m * n_a;
  ta::Waypoint hover = plan.at(1);
  hover.p_a = p_a + acfg.touch_hover_m() * n_a;
  hover.roll_rad += roll_extra_rad;
  hover_at(sim, ctl, hover, &io);
  const double overtravel =
      acfg.touch_max_correction_m() + acfg.touch_spring_travel_m() + acfg.touch_spring_check_m();
  touch.start(p_a, n_a, hover.roll_rad, overtravel, acfg.touch_spring_travel_m());
  for (int i = 0; i < 2000 && touch.state() == ta::TouchOff::State::kDescending; ++i) {
    run.out = touch.update(true_q(sim), io.current, sim.time_s());
    command(sim, run.out.qdot_radps);
    io.take(sim.step(0.05));
    run.in_contact = run.in_contact || sim.valve().engaged(sim.T_w_p().inverse() * sim.T_w_e());
  }
  run.true_tip_above_pad_m =
      sim.valve().cross_p().z() - (sim.T_w_p().inverse() * sim.T_w_e()).translation().z();
  const double angle_before = sim.valve().angle_rad();
  const double z0 = (sim.T_w_p().inverse() * sim.T_w_e()).translation().z();
  for (int i = 0; i < 200; ++i) {
    command(sim, ctl.update(true_q(sim), hover).qdot_radps);
    io.take(sim.step(0.05));
  }
  run.lifted_m = z0 - (sim.T_w_p().inverse() * sim.T_w_e()).translation().z();
  EXPECT_EQ(sim.collisions(), 0u);
  EXPECT_EQ(sim.valve_slips(), 0u);
  EXPECT_NEAR(sim.valve().angle_rad(), angle_before, 0.01);  // pressed, not turned
  return run;
}
}  // namespace

TEST(ArmSim, TouchOffOnTheValvesSpringMeasuresTheTool) {
  for (uint64_t seed : {3u, 5u, 7u}) {
    for (double offset : {0.0, 0.006, -0.005}) {
      const TouchRun r = touch_valve(offset, seed);
      std::printf("seed %llu, cross believed %+.1f mm: %s; true tool error %.2f mm\n",
                  static_cast<unsigned long long>(seed), offset * 1e3, r.out.detail.c_str(),
                  r.tool_error_m * 1e3);
      ASSERT_EQ(r.out.state, ta::TouchOff::State::kDone) << r.out.detail;
      EXPECT_TRUE(r.in_contact);
      // Pointing straight down, the correction is the height: the tool's error less the
      // cross believed higher than it is.
      EXPECT_NEAR(r.out.correction_m, r.tool_error_m - offset, 3e-4);
      EXPECT_NEAR(r.true_tip_above_pad_m, -acfg_travel(), 2e-4);  // held at the spring's stop
      EXPECT_GT(r.lifted_m, 0.02);
    }
  }
  // The notch across the crossbar: the V does not take the handle, nothing is pressed, and the
  // stop alone (the flanks on the bar) is not taken for the cross.
  const TouchRun across = touch_valve(0.0, 3, 1.5708);
  EXPECT_EQ(across.out.state, ta::TouchOff::State::kFailed) << across.out.detail;
  EXPECT_NE(across.out.detail.find("no spring's press"), std::string::npos) << across.out.detail;
  EXPECT_FALSE(across.in_contact);
}

// The press on the stab handle's spring (ArmConfig.connector_touch): the jaws close on the
// plugged stab's handle, go up with it (the stab slides in its socket) and come down through
// the handle's spring until its stop holds the arm; the seat is the stop less the spring's
// travel. As above, the joint estimate is the truth and the kinematics the true links with the
// nominal tool: with the seat believed where it is the height found is the tool's error, and a
// seat believed higher than it is is found that much lower.
namespace {
// The plugged stab's handle (its seat, z into the socket) in the rig's true arm base A.
Eigen::Isometry3d true_handle_a(const TouchRig& rig) {
  Eigen::Isometry3d T_p_h = Eigen::Isometry3d::Identity();
  T_p_h.translation() = rig.sim.hotstab().socket_top_p();
  return Eigen::Isometry3d(rig.T_a_p.matrix()) * T_p_h;
}

// The jaws open, to the grasp plan's pre and grasp points for a handle believed at T_a_h, the
// jaws closed on it: the plan, and whether the simulator's stab is held.
std::vector<ta::Waypoint> grasp_stab(TouchRig& rig, const Eigen::Isometry3d& T_a_h, bool* grasped) {
  auto& [sim, acfg, kin, ctl, touch, tool_error_m, T_a_p, io] = rig;
  const auto plan = ta::GraspPlanner(acfg, kin).connector_unplug(T_a_h);
  EXPECT_EQ(plan.size(), 3u);
  auto grip = [&](triton::hw::GripperCommand::Action a) {
    triton::hw::GripperCommand g;
    g.set_action(a);
    sim.set_gripper(g);
    for (int i = 0; i < 20; ++i)
      io.take(sim.step(0.05));
  };
  grip(triton::hw::GripperCommand::ACTION_OPEN);
  hover_at(sim, ctl, plan.at(0), &io);
  hover_at(sim, ctl, plan.at(1), &io);
  grip(triton::hw::GripperCommand::ACTION_CLOSE);
  *grasped = sim.hotstab().grasped();
  return plan;
}

struct StabPress {
  ta::TouchOff::Output out;
  double tool_error_m = 0;
  bool grasped = false;
  triton::sim::HotStabState state_after = triton::sim::HOTSTAB_FREE;
  uint32_t collisions = 0, arm_collisions = 0;
  int jams = 0;
};

StabPress press_stab(double seat_offset_m, uint64_t seed, double spring_travel_m) {
  StabPress run;
  TouchRig rig(arm_scenario(false), seed);
  auto& [sim, acfg, kin, ctl, touch, tool_error_m, T_a_p, io] = rig;
  run.tool_error_m = tool_error_m;
  const Eigen::Vector3d n_a = T_a_p.linear() * Eigen::Vector3d(0, 0, -1);  // up the stab
  Eigen::Isometry3d T_a_h = true_handle_a(rig);
  T_a_h.translation() += seat_offset_m * n_a;
  const auto plan = grasp_stab(rig, T_a_h, &run.grasped);
  ta::Waypoint lift = plan.at(1);
  lift.p_a += acfg.connector_touch_lift_m() * n_a;
  hover_at(sim, ctl, lift, &io);
  const double deep = acfg.touch_max_correction_m() + spring_travel_m + acfg.touch_spring_check_m();
  touch.start(plan.at(1).p_a, n_a, lift.roll_rad, deep, spring_travel_m);
  for (int i = 0; i < 2000 && touch.state() == ta::TouchOff::State::kDescending; ++i) {
    run.out = touch.update(true_q(sim), io.current, sim.time_s());
    command(sim, run.out.qdot_radps);
    io.take(sim.step(0.05));
  }
  run.state_after = sim.hotstab().state();
  run.collisions = sim.collisions();
  run.arm_collisions = sim.arm_collisions();
  run.jams = sim.hotstab().jams();
  return run;
}
}  // namespace

TEST(ArmSim, PressOnTheStabHandlesSpringFindsTheSeat) {
  const double travel = arm_cfg().connector_spring_travel_m();
  for (uint64_t seed : {3u, 5u}) {
    for (double offset : {0.0, 0.005, -0.004}) {
      const StabPress r = press_stab(offset, seed, travel);
      std::printf("seed %llu, seat believed %+.1f mm: %s; true tool error %.2f mm\n",
                  static_cast<unsigned long long>(seed), offset * 1e3, r.out.detail.c_str(),
                  r.tool_error_m * 1e3);
      EXPECT_TRUE(r.grasped);
      ASSERT_EQ(r.out.state, ta::TouchOff::State::kDone) << r.out.detail;
      EXPECT_NEAR(r.out.height_m, r.tool_error_m - offset, 3e-4);
      EXPECT_EQ(r.state_after, triton::sim::HOTSTAB_PLUGGED);  // pressed home, not pulled out
      EXPECT_EQ(r.collisions, 0u);
      EXPECT_EQ(r.arm_collisions, 0u);
      EXPECT_EQ(r.jams, 0);
    }
  }
  // The handle's spring believed 1 cm shorter than it is: the stop less the travel believed
  // puts the seat 1 cm too low, where the currents show no press: the press fails.
  const StabPress wrong = press_stab(0.0, 3, travel - 0.010);
  EXPECT_EQ(wrong.out.state, ta::TouchOff::State::kFailed) << wrong.out.detail;
}

// The centring on the handle's lateral spring (ArmConfig.centre_scan_*): the jaws close on the
// plugged stab's handle where it is believed, off its axis by a lateral error; held still at
// points across the believed axis, the slew's and the shoulder's and elbow's currents show the
// spring's pull, and the bottoms of their Vs put the axis where it is. Lateral errors are not
// touched by the nominal tool (x_E is vertical), so the axis found is the true one.
namespace {
struct Centred {
  ta::CentreScan::Output out;
  Eigen::Vector3d true_axis_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d up_a = Eigen::Vector3d::UnitZ();
  uint32_t arm_collisions = 0;
  int jams = 0;
  triton::sim::HotStabState state_after = triton::sim::HOTSTAB_FREE;
};

Centred centre_on_stab(const Eigen::Vector3d& lateral_error_p, uint64_t seed) {
  Centred run;
  TouchRig rig(arm_scenario(false), seed);
  auto& [sim, acfg, kin, ctl, touch, tool_error_m, T_a_p, io] = rig;
  run.up_a = T_a_p.linear() * Eigen::Vector3d(0, 0, -1);
  Eigen::Isometry3d T_a_h = true_handle_a(rig);
  run.true_axis_a = T_a_h.translation();
  T_a_h.translation() += T_a_p.linear() * lateral_error_p;
  bool grasped = false;
  const auto plan = grasp_stab(rig, T_a_h, &grasped);
  EXPECT_TRUE(grasped);
  // 2 mm above the seat: the stab in its socket, its axial spring not pressed.
  ta::Waypoint above = plan.at(1);
  above.p_a += 0.002 * run.up_a;
  hover_at(sim, ctl, above, &io);
  ta::CentreScan scan(acfg, kin);
  scan.start(above.p_a, run.up_a, above.roll_rad, true_q(sim));
  for (int i = 0; i < 4000 && scan.state() == ta::CentreScan::State::kScanning; ++i) {
    run.out = scan.update(true_q(sim), io.current, sim.time_s());
    command(sim, run.out.qdot_radps);
    io.take(sim.step(0.05));
  }
  run.arm_collisions = sim.arm_collisions();
  run.jams = sim.hotstab().jams();
  run.state_after = sim.hotstab().state();
  return run;
}

Eigen::Vector3d across(const Eigen::Vector3d& v, const Eigen::Vector3d& up) {
  return v - v.dot(up) * up;
}
}  // namespace

TEST(ArmSim, CentringOnTheHandlesLateralSpringFindsTheStabsAxis) {
  for (uint64_t seed : {3u, 5u}) {
    for (const Eigen::Vector3d& e :
         {Eigen::Vector3d(0.003, -0.002, 0), Eigen::Vector3d(0, 0, 0),
          Eigen::Vector3d(-0.004, 0.0035, 0), Eigen::Vector3d(0.005, 0.004, 0)}) {
      const Centred r = centre_on_stab(e, seed);
      const Eigen::Vector3d off = across(r.out.axis_a - r.true_axis_a, r.up_a);
      std::printf("seed %llu, believed %+.1f %+.1f mm off: %s; axis found %.2f mm off\n",
                  static_cast<unsigned long long>(seed), e.x() * 1e3, e.y() * 1e3,
                  r.out.detail.c_str(), off.norm() * 1e3);
      ASSERT_EQ(r.out.state, ta::CentreScan::State::kDone);
      EXPECT_TRUE(r.out.found_slew && r.out.found_shoulder) << r.out.detail;
      EXPECT_LT(off.norm(), 0.0006);
      EXPECT_EQ(r.arm_collisions, 0u);
      EXPECT_EQ(r.jams, 0);
      EXPECT_EQ(r.state_after, triton::sim::HOTSTAB_IN_SOCKET);
    }
  }
  // Believed 12 mm off along x: beyond the 8 mm scan, the V's bottom is at its end in the
  // direction that carries it: not taken.
  const Centred far = centre_on_stab(Eigen::Vector3d(0.012, 0, 0), 3);
  EXPECT_FALSE(far.out.found_slew && far.out.found_shoulder) << far.out.detail;
}

// fit_v on synthetic readings: the bottom through noise, and no V in a flat line.
TEST(CentreScan, VFitFindsTheBottomAndRefusesAFlatLine) {
  std::vector<double> s, y, flat;
  uint32_t state = 12345;
  auto noise = [&] {
    state = state * 1664525u + 1013904223u;
    return (static_cast<double>(state >> 8) / 16777216.0 - 0.5) * 0.01;  // +-5 mA
  };
  for (int k = 0; k < 5; ++k) {
    const double sk = -0.006 + 0.003 * k;
    s.push_back(sk);
    y.push_back(0.3 + 20.0 * std::abs(sk - 0.0017) + noise());
    flat.push_back(0.3 + noise());
  }
  const auto v = ta::fit_v(s, y, -0.006, 0.006);
  ASSERT_TRUE(v.has_value());
  EXPECT_NEAR(v->bottom_m, 0.0017, 3e-4);
  EXPECT_NEAR(v->slope, 20.0, 2.0);
  EXPECT_GT(v->t_stat, 6.0);
  const auto f = ta::fit_v(s, flat, -0.006, 0.006);
  ASSERT_TRUE(f.has_value());
  EXPECT_LT(f->t_stat, 6.0);
}
