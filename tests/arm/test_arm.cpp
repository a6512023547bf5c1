// ARM5E kinematics, J+ controller and grasp planner, no simulator.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "triton/arm/arm.hpp"
#include "triton/config.hpp"
#include "triton_test_paths.hpp"

namespace ta = triton::arm;

namespace {
triton::config::ArmConfig arm_cfg() {
  return triton::config::load<triton::config::ArmConfig>(triton::test::source_dir() +
                                                         "/config/vehicle/arm/arm.pbtxt");
}
}  // namespace

TEST(ArmKinematics, JacobianMatchesFiniteDifferences) {
  const ta::Kinematics kin(arm_cfg());
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const ta::JointVec q(0.8 * u(rng), -0.3 + 0.9 * u(rng), -1.3 + 1.3 * u(rng), 3 * u(rng));
    const auto J = kin.jacobian(q);
    for (int j = 0; j < ta::kJoints; ++j) {
      const double h = 1e-6;
      ta::JointVec qp = q, qm = q;
      qp(j) += h;
      qm(j) -= h;
      const Eigen::Vector3d dp = (kin.fk(qp).translation() - kin.fk(qm).translation()) / (2 * h);
      const Eigen::Matrix3d dR = (kin.fk(qp).linear() - kin.fk(qm).linear()) / (2 * h);
      const Eigen::Matrix3d W = dR * kin.fk(q).linear().transpose();  // [w]x
      const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
      EXPECT_LT((J.col(j).head<3>() - dp).norm(), 1e-6) << "joint " << j;
      EXPECT_LT((J.col(j).tail<3>() - w).norm(), 1e-6) << "joint " << j;
    }
  }
}

TEST(ArmKinematics, InverseKinematicsRoundTripsOverTheWorkspace) {
  const auto cfg = arm_cfg();
  const ta::Kinematics kin(cfg);
  int n = 0;
  double max_q = 0, max_p = 0, max_r = 0;
  for (double q0 = -0.8; q0 <= 0.8; q0 += 0.2) {
    for (double q1 = -1.2; q1 <= 0.6; q1 += 0.15) {
      for (double q2 = -2.55; q2 <= -0.05; q2 += 0.25) {
        for (double q3 : {-3.0, -1.0, 0.0, 2.0}) {
          const ta::JointVec q(q0, q1, q2, q3);
          const Eigen::Isometry3d T = kin.fk(q);
          // The tip folded back behind the slew axis is the other slew solution.
          const Eigen::Vector3d u =
              Eigen::AngleAxisd(-q0, Eigen::Vector3d::UnitZ()) * T.translation();
          if (u.x() < 0.02) {
            continue;
          }
          const auto back = kin.ik(T);
          ASSERT_TRUE(back.has_value());
          ++n;
          max_q = std::max(max_q, (*back - q).cwiseAbs().maxCoeff());
          const auto p = kin.ik(Eigen::Vector3d(T.translation()), q3);
          ASSERT_TRUE(p.has_value());
          max_p = std::max(max_p, (kin.fk(*p).translation() - T.translation()).norm());
          max_r = std::max(max_r, (kin.fk(*back).matrix() - T.matrix()).norm());
        }
      }
    }
  }
  EXPECT_GT(n, 1000);
  EXPECT_LT(max_q, 1e-9);
  EXPECT_LT(max_p, 1e-9);
  EXPECT_LT(max_r, 1e-9);
  // Out of reach: no solution.
  EXPECT_FALSE(kin.ik(Eigen::Vector3d(2.0, 0, 0), 0).has_value());
}

TEST(ArmKinematics, ConfigErrorsNameTheField) {
  auto cfg = arm_cfg();
  cfg.mutable_joint(1)->set_min_rad(1.0);
  try {
    ta::Kinematics k(cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint[1].min_rad"), std::string::npos) << e.what();
  }
  cfg = arm_cfg();
  cfg.add_park_pose_rad(0);
  EXPECT_THROW(ta::Kinematics{cfg}, std::invalid_argument);
}

// Integrate the controller's joint velocities (kinematic arm) to waypoints.
TEST(ArmController, JPlusConvergesToWaypointsAndRespectsLimits) {
  const auto cfg = arm_cfg();
  const ta::Kinematics kin(cfg);
  const ta::Controller ctl(cfg, kin);
  const ta::JointVec park = ta::joints_of(cfg.park_pose_rad(), "park");
  const std::vector<Eigen::Vector3d> targets = {
      {0.30, 0.0, 0.64}, {0.25, -0.20, 0.60}, {0.35, 0.15, 0.55}, {0.40, 0.0, 0.30}};
  for (const auto& p : targets) {
    ta::JointVec q = park;
    ta::Waypoint w;
    w.p_a = p;
    w.roll_rad = 0.5;
    w.tolerance_m = cfg.position_tolerance_m();
    bool reached = false;
    double t = 0;
    for (; t < 60 && !reached; t += 0.02) {
      const auto out = ctl.update(q, w);
      reached = out.reached;
      for (int j = 0; j < ta::kJoints; ++j) {
        EXPECT_LE(std::abs(out.qdot_radps(j)), cfg.joint(j).max_speed_radps() + 1e-12);
      }
      q += 0.02 * out.qdot_radps;
      ASSERT_TRUE(kin.within_limits(q, -1e-3)) << q.transpose();
    }
    EXPECT_TRUE(reached) << p.transpose() << " error " << (kin.fk(q).translation() - p).norm();
    EXPECT_LT((kin.fk(q).translation() - p).norm(), cfg.position_tolerance_m());
    EXPECT_NEAR(q(3), 0.5, cfg.roll_tolerance_rad());
  }
  // A target beyond the slew limit: the slew stops at its limit, the others keep working.
  ta::JointVec q = park;
  ta::Waypoint far;
  far.p_a = Eigen::Vector3d(0.2, 0.5, 0.5);  // atan2(0.5, 0.2) = 1.19 rad > 0.8
  for (double t = 0; t < 30; t += 0.02) {
    q += 0.02 * ctl.update(q, far).qdot_radps;
  }
  EXPECT_LE(q(0), kin.hi(0));
  EXPECT_GT(q(0), kin.hi(0) - 0.05);
  EXPECT_TRUE(kin.within_limits(q, -1e-3));
}

// The final settle: the controller alone stops where the tip enters the 2 mm tolerance; with
// the settle it keeps servoing to within settle_tolerance_m (or settle_max_s), also with
// the encoders' 0.0017 rad counts quantising the joint readings; a loose waypoint
// (transition) passes straight through; a reached waypoint stays reached.
TEST(ArmController, SettleBringsTheTipWellInsideTheTolerance) {
  auto cfg = arm_cfg();
  const ta::Kinematics kin(cfg);
  const ta::Controller ctl(cfg, kin);
  ASSERT_GT(cfg.settle_max_s(), 0);
  ASSERT_LT(cfg.settle_tolerance_m(), 0.5 * cfg.position_tolerance_m());
  const ta::JointVec park = ta::joints_of(cfg.park_pose_rad(), "park");
  const double count = 0.0017;
  auto quantised = [&](const ta::JointVec& q) {
    ta::JointVec r = q;
    for (int j = 0; j < ta::kJoints; ++j)
      r(j) = count * std::round(q(j) / count);
    return r;
  };
  const std::vector<Eigen::Vector3d> targets = {
      {0.30, 0.0, 0.64}, {0.25, -0.20, 0.60}, {0.35, 0.15, 0.55}, {0.40, 0.0, 0.30}};
  double worst_plain = 0, worst_settled = 0, longest_s = 0;
  for (const auto& p : targets) {
    for (const bool settle : {false, true}) {
      ta::WaypointSettle st(cfg);
      ta::JointVec q = park;
      ta::Waypoint w;
      w.name = "wp";
      w.p_a = p;
      w.roll_rad = 0.5;
      w.tolerance_m = cfg.position_tolerance_m();
      bool reached = false;
      double t = 0, inside_s = -1;
      for (; t < 60 && !reached; t += 0.05) {
        const auto out = ctl.update(quantised(q), w);
        if (out.reached && inside_s < 0)
          inside_s = t;
        reached = settle ? st.update(w, out, t) : out.reached;
        if (!reached)
          q += 0.05 * out.qdot_radps;
      }
      ASSERT_TRUE(reached) << p.transpose();
      const double e = (kin.fk(q).translation() - p).norm();
      if (settle) {
        worst_settled = std::max(worst_settled, e);
        longest_s = std::max(longest_s, t - inside_s);
        // Stays reached while the controller says so.
        EXPECT_TRUE(st.update(w, ctl.update(quantised(q), w), t + 0.05));
      } else {
        worst_plain = std::max(worst_plain, e);
      }
    }
  }
  std::printf("true tip error at reached: plain %.2f mm, settled %.2f mm (settle <= %.2f s)\n",
              worst_plain * 1e3, worst_settled * 1e3, longest_s);
  EXPECT_GT(worst_plain, 0.8 * cfg.position_tolerance_m());  // stops at the tolerance's edge
  EXPECT_LT(worst_settled, 1.2e-3);                          // within about a count of the target
  EXPECT_LE(longest_s, cfg.settle_max_s() + 0.06);
  // A loose waypoint (4x the tolerance) is reached as the controller says.
  ta::WaypointSettle st(cfg);
  ta::Waypoint loose;
  loose.name = "transition";
  loose.tolerance_m = 4 * cfg.position_tolerance_m();
  ta::Controller::Output o;
  o.reached = true;
  o.error_m = 0.9 * loose.tolerance_m;
  EXPECT_TRUE(st.update(loose, o, 0.0));
}

TEST(GraspPlanner, ValveAndConnectorWaypointsRelativeToTheObject) {
  const auto cfg = arm_cfg();
  const ta::Kinematics kin(cfg);
  const ta::GraspPlanner plan(cfg, kin);
  // The valve under the docked arm: cross at A (0.30, 0, 0.64), crossbar along -y_A.
  Eigen::Isometry3d T_a_v = Eigen::Isometry3d::Identity();
  T_a_v.translation() = Eigen::Vector3d(0.30, 0, 0.64);
  T_a_v.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto v = plan.valve(T_a_v);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].name, "valve_pre");
  EXPECT_NEAR((v[0].p_a - v[1].p_a).norm(), cfg.valve_approach_height_m(), 1e-12);
  EXPECT_LT(v[0].p_a.z(), v[1].p_a.z());  // above (z_A down)
  EXPECT_NEAR(v[2].roll_rad - v[1].roll_rad, cfg.valve_turn_rad(), 1e-12);
  // At the manipulation waypoint the V notch lies along the crossbar and x_E points down.
  const auto q = kin.ik(v[1].p_a, v[1].roll_rad);
  ASSERT_TRUE(q.has_value());
  const Eigen::Matrix3d R = kin.fk(*q).linear();
  EXPECT_GT(std::abs(R.col(1).dot(T_a_v.linear().col(1))), std::cos(0.1));
  EXPECT_GT(R.col(0).z(), std::cos(0.2));
  EXPECT_LE(v[2].roll_rad, kin.hi(3));
  // Connector: pre, manipulation, unplug along the socket axis.
  Eigen::Isometry3d T_a_h = Eigen::Isometry3d::Identity();
  T_a_h.translation() = Eigen::Vector3d(0.25, -0.20, 0.60);
  const auto c = plan.connector_unplug(T_a_h);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_NEAR((c[2].p_a - c[1].p_a).norm(), cfg.unplug_lift_m(), 1e-12);
  EXPECT_NEAR((c[2].p_a - c[1].p_a).normalized().dot(-T_a_h.linear().col(2)), 1.0, 1e-12);
  const auto pl = plan.connector_plug(T_a_h);
  ASSERT_EQ(pl.size(), 2u);
  EXPECT_LT((pl[1].p_a - T_a_h.translation()).norm(), 1e-12);
  // Out of reach: no plan.
  T_a_v.translation() = Eigen::Vector3d(1.5, 0, 0.6);
  EXPECT_TRUE(plan.valve(T_a_v).empty());
}

// The T_a_c / joint-offset / link-length calibration on synthetic detections: a true arm
// whose links are off by a few mm and whose homed zeros are off by ~0.01 rad, a known
// camera, marker centres detected with 0.5 mm noise at the configured calibration poses.
// The fit must recover T_a_c and put the tip the vehicle believes in on the true tip at
// work poses the camera never saw the marker at (x_E down over the shelf), within 1 mm;
// the nominal arm with the old rigid fit is several mm off there.
TEST(VisualServo, CalibrationRecoversTacAndLinkLengthsFromNoisyDetections) {
  const auto cfg = arm_cfg();
  const ta::Kinematics nominal(cfg);
  auto true_cfg = cfg;
  true_cfg.set_shoulder_offset_m(cfg.shoulder_offset_m() + 0.004);
  true_cfg.set_upper_arm_m(cfg.upper_arm_m() - 0.005);
  true_cfg.set_forearm_m(cfg.forearm_m() + 0.003);
  const ta::Kinematics truth(true_cfg);
  const ta::JointVec zero_err(0.0, 0.012, -0.009, 0.0);  // true = internal + zero_err
  Eigen::Isometry3d T_a_c = Eigen::Isometry3d::Identity();
  T_a_c.linear() = (Eigen::AngleAxisd(1.5708, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(-0.26, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
  T_a_c.translation() = Eigen::Vector3d(0.35, -0.06, 0.05);
  const Eigen::Isometry3d T_e_m = ta::pose_of(cfg.t_e_m());
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0005);
  auto calibrate = [&](bool lengths) {
    auto c = cfg;
    c.set_calibrate_lengths(lengths);
    ta::VisualServo servo(c, nominal);
    const auto& poses = cfg.calibration_pose_rad();
    for (int k = 0; k + 3 < poses.size(); k += 4) {
      const ta::JointVec q_int(poses.Get(k), poses.Get(k + 1), poses.Get(k + 2), poses.Get(k + 3));
      for (int f = 0; f < 3; ++f) {
        Eigen::Isometry3d T_c_m = T_a_c.inverse() * truth.fk(q_int + zero_err) * T_e_m;
        T_c_m.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        servo.add_calibration(q_int, T_c_m);
      }
    }
    EXPECT_TRUE(servo.finish_calibration());
    return servo;
  };
  const ta::VisualServo servo = calibrate(true);
  const ta::VisualServo rigid = calibrate(false);
  // T_a_c at the work volume (the points it maps there, 0.5-0.7 m below the camera).
  double worst_tip = 0, worst_tip_rigid = 0, worst_map = 0;
  for (const ta::JointVec& q_int :
       {ta::JointVec(0.0, -0.82, -0.75, 0.0), ta::JointVec(-0.3, -0.7, -1.0, 0.5),
        ta::JointVec(0.25, -0.9, -0.6, -0.3), ta::JointVec(-0.1, -0.6, -1.1, 1.0)}) {
    const Eigen::Vector3d tip_true = truth.fk(q_int + zero_err).translation();
    // Objects seen by the camera at the true tip are mapped into A with the estimate.
    const Eigen::Vector3d p_c = T_a_c.inverse() * tip_true;
    const Eigen::Vector3d obj_est = servo.T_a_c() * p_c;
    // The relative error tip - object is what the grasp needs.
    const Eigen::Vector3d tip_est = nominal.fk(servo.corrected(q_int)).translation();
    worst_tip = std::max(worst_tip, (tip_est - obj_est).norm());
    worst_map = std::max(worst_map, (obj_est - tip_true).norm());
    const Eigen::Vector3d tip_rigid = nominal.fk(rigid.corrected(q_int)).translation();
    worst_tip_rigid = std::max(worst_tip_rigid, ((tip_rigid - rigid.T_a_c() * p_c)).norm());
  }
  std::printf(
      "tip vs object at work poses: %.2f mm (rigid fit, nominal lengths %.2f mm); "
      "object mapping %.2f mm; lengths %.1f %.1f %.1f mm; fit rms %.2f mm\n",
      worst_tip * 1e3, worst_tip_rigid * 1e3, worst_map * 1e3,
      servo.length_corrections_m()(0) * 1e3, servo.length_corrections_m()(1) * 1e3,
      servo.length_corrections_m()(2) * 1e3, servo.calibration_rms_m() * 1e3);
  EXPECT_LT(worst_tip, 0.001);
  EXPECT_GT(worst_tip_rigid, 2 * worst_tip);
  // corrected() stays on the arm's own branch at every pose, the folded calibration poses
  // too (tip behind the slew axis): the nominal tip there is the calibrated arm's tip.
  const auto& poses = cfg.calibration_pose_rad();
  for (int k = 0; k + 3 < poses.size(); k += 4) {
    const ta::JointVec q_int(poses.Get(k), poses.Get(k + 1), poses.Get(k + 2), poses.Get(k + 3));
    const ta::JointVec qc = servo.corrected(q_int);
    EXPECT_LT((qc - q_int).cwiseAbs().maxCoeff(), 0.1) << "pose " << k / 4;
    EXPECT_LT((nominal.fk(qc).translation() -
               servo.calibrated_kinematics().fk(q_int + servo.offset()).translation())
                  .norm(),
              1e-5)
        << "pose " << k / 4;
  }
  EXPECT_NEAR(servo.length_corrections_m()(1), -0.005, 0.002);
  EXPECT_NEAR(servo.length_corrections_m()(2), 0.003, 0.002);
  EXPECT_LT(servo.calibration_rms_m(), 0.0012);
}

// The touch-off's tool correction: the tip moves along x_E, the marker stays on the wrist.
TEST(VisualServo, ToolCorrectionMovesTheTipAlongTheToolNotTheMarker) {
  const auto cfg = arm_cfg();
  const ta::Kinematics nominal(cfg);
  ta::VisualServo servo(cfg, nominal);
  const ta::JointVec q(0.1, -0.8, -0.8, 0.4);
  // Uncalibrated, no correction: corrected() is the reading.
  EXPECT_LT((servo.corrected(q) - q).norm(), 1e-12);
  servo.set_tool_correction(0.003);
  EXPECT_DOUBLE_EQ(servo.tool_correction_m(), 0.003);
  const Eigen::Isometry3d T0 = nominal.fk(q);
  const Eigen::Vector3d tip = nominal.fk(servo.corrected(q)).translation();
  EXPECT_LT((tip - (T0.translation() + 0.003 * T0.linear().col(0))).norm(), 1e-6);
  EXPECT_NEAR(servo.calibrated_kinematics().fk(q).translation().x() - T0.translation().x(),
              0.003 * T0.linear()(0, 0), 1e-9);
  servo.reset();
  EXPECT_DOUBLE_EQ(servo.tool_correction_m(), 0.0);
  EXPECT_LT((servo.corrected(q) - q).norm(), 1e-12);
}

TEST(TouchOff, ConfigErrorsNameTheField) {
  const auto good = arm_cfg();
  const ta::Kinematics kin(good);
  for (const char* field : {"touch_speed_mps", "touch_spring_speed_mps", "touch_spring_check_m"}) {
    auto cfg = good;
    const auto* f = cfg.GetDescriptor()->FindFieldByName(field);
    ASSERT_NE(f, nullptr) << field;
    cfg.GetReflection()->SetDouble(&cfg, f, 0);
    try {
      ta::TouchOff t(cfg, kin);
      ADD_FAILURE() << "accepted " << field << " 0";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

// The knee on synthetic readings: a descent at 2 mm/s, the shoulder's current rising 14 mA
// per mm of press from the knee, through the drive's 0.3 s lag, with 20 mA of noise and a
// step 20 mm above the knee (the V's flanks meeting the bar), down to a stop 20 mm below it.
TEST(TouchOff, SpringKneeFoundThroughTheLagAndTheNoise) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (double knee_m : {0.0, 0.004, -0.006}) {
    std::vector<ta::TouchSample> samples;
    const double stop_m = knee_m - 0.02;
    double lagged = 0;
    for (double t = 0, h = 0.04; h > stop_m; t += 0.05, h -= 0.002 * 0.05) {
      const double press = std::max(0.0, knee_m - h);
      lagged += (press - lagged) * (1.0 - std::exp(-0.05 / 0.3));
      const double step = h < knee_m + 0.02 ? 0.05 : 0.0;
      ta::TouchSample s;
      s.t_s = t;
      s.height_m = h;
      s.current_a = {0.3 + noise(rng), 0.3 + step + 14.0 * lagged + noise(rng), 0.3 + noise(rng)};
      samples.push_back(s);
    }
    const auto k = ta::fit_spring_knee(samples, stop_m, 0.3, stop_m + 0.015, stop_m + 0.025);
    ASSERT_TRUE(k.has_value());
    EXPECT_NEAR(k->height_m, knee_m, 5e-4) << knee_m;
    EXPECT_EQ(k->joint, 1);
    EXPECT_NEAR(k->slope_a_per_m, 14.0, 2.0);
    EXPECT_GT(k->t_stat, 8.0);
    // Searched with the step inside the fit (a window reaching 20 mm above the knee), the
    // step's own rise is taken for the press.
    const auto wide = ta::fit_spring_knee(samples, stop_m, 0.3, stop_m + 0.001, stop_m + 0.045);
    ASSERT_TRUE(wide.has_value());
    EXPECT_GT(std::abs(wide->height_m - knee_m), 1e-3) << knee_m;
  }
  // Too few readings above the stop: none.
  EXPECT_FALSE(ta::fit_spring_knee({}, 0.0, 0.3, 0.01, 0.02).has_value());
}
