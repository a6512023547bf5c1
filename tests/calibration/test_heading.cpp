// The DVL yaw / AHRS heading offset estimate on synthetic runs with known offsets (a vehicle
// flying legs before a panel, detections with the detector's kind of noise, a misaligned,
// biased, noisy DVL with spikes, an offset noisy AHRS), its errors on runs that lack what it
// needs, its config checks, and the navigation filter's use of the result.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/heading.hpp"
#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Truth {
  double dvl_yaw_rad = 0.6 * kDeg;
  double dvl_scale = 0.003;
  Eigen::Vector2d dvl_bias_mps{0.002, -0.0015};
  double ahrs_offset_rad = -0.8 * kDeg;
  double panel_yaw_w_rad = M_PI;   // faces -x_W
  bool surge = true, sway = true;  // which legs are flown
  bool panel_seen = true;
  double standoff_m = 1.1;  // camera to the panel's face at the start
  double noise = 1;         // scale of every sensor noise (0: exact sensors)
};

triton::config::HeadingCalibrationConfig config() {
  return triton::config::load<triton::config::HeadingCalibrationConfig>(
      triton::test::source_dir() + "/config/calibration/heading.pbtxt");
}

triton::config::CameraMount mount() {
  triton::config::CameraMount m;
  m.set_x_m(0.7);
  m.set_z_m(-0.1);
  m.set_yaw_rad(0.004);  // a calibrated mount's small rotation
  return m;
}

Eigen::Matrix3d rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// A kinematic run: holds and legs in B (velocity profile with 2 s ramps), the heading wobbling
// by +-0.3 deg, sampled at the sensors' rates.
tc::HeadingRecording simulate(const Truth& tr, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, tr.noise);
  const auto mnt = mount();
  Eigen::Matrix3d nominal;
  nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Matrix3d r_b_c =
      nominal * triton::geometry::rot_zyx(mnt.roll_rad(), mnt.pitch_rad(), mnt.yaw_rad());
  const Eigen::Vector3d t_b_c(mnt.x_m(), mnt.y_m(), mnt.z_m());
  // The panel at the origin of W facing -x_W; the vehicle starts standoff + 0.7 m in front.
  const Eigen::Matrix3d r_w_p = rz(tr.panel_yaw_w_rad);
  const Eigen::Vector3d p_w_p(0, 0, 0);
  // Legs: (axis, speed, duration), each followed by a hold that returns (a leg back).
  struct Leg {
    int axis;
    double speed, duration;
  };
  std::vector<Leg> legs;
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < 10 && tr.surge; ++i)
      legs.push_back({0, -0.25, 6}), legs.push_back({0, 0.25, 6});
    for (int i = 0; i < 6 && tr.sway; ++i)
      legs.push_back({1, 0.12, 3}), legs.push_back({1, -0.12, 3});
  }
  // Velocity in B as a function of time: 5 s hold, then each leg with a 1 s hold after it.
  std::vector<std::pair<double, Leg>> schedule;
  double t = 5;
  for (const auto& l : legs) {
    schedule.push_back({t, l});
    t += l.duration + 1;
  }
  t += 5;
  const double end_s = t;
  auto v_b = [&](double ts) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (const auto& [t0, l] : schedule) {
      const double rel = ts - t0;
      if (rel < 0 || rel > l.duration)
        continue;
      const double ramp = std::min({1.0, rel / 1.0, (l.duration - rel) / 1.0});
      v(l.axis) = l.speed * ramp;
    }
    return v;
  };
  auto yaw_true = [&](double ts) {
    return tr.panel_yaw_w_rad + M_PI + 0.3 * kDeg * std::sin(2 * M_PI * ts / 23.0);
  };
  auto yaw_rate = [&](double ts) {
    return 0.3 * kDeg * 2 * M_PI / 23.0 * std::cos(2 * M_PI * ts / 23.0);
  };
  tc::HeadingRecording rec;
  Eigen::Vector3d p_w_b = p_w_p + r_w_p * Eigen::Vector3d(tr.standoff_m + 0.7, 0, 0);
  p_w_b.z() += 0.1;
  const double h = 0.01;
  int step = 0;
  for (double ts = 0; ts < end_s; ts += h, ++step) {
    const Eigen::Matrix3d r_w_b = rz(yaw_true(ts));
    const Eigen::Vector3d v = v_b(ts);
    if (step % 20 == 0) {  // panel, 5 Hz of the camera's 10
      const Eigen::Vector3d p_b_p = r_w_b.transpose() * (p_w_p - p_w_b);
      const Eigen::Vector3d p_c_p = r_b_c.transpose() * (p_b_p - t_b_c);
      const double range = p_c_p.norm();
      // Noise: 1 mm per m of range across the line of sight, 5 mm per m along; rotation
      // 0.3 deg per m.
      const double s_lat = 0.001 * range, s_rng = 0.005 * range, s_rot = 0.3 * kDeg * range;
      triton::telemetry::DetectionReport d;
      d.mutable_header()->set_stamp_s(ts);
      d.set_target(triton::telemetry::DETECTION_TARGET_PANEL);
      d.set_camera_id(triton::common::CAMERA_FRONT);
      d.set_found(tr.panel_seen);
      const Eigen::Vector3d u = p_c_p / range;
      Eigen::Vector3d e1 = u.cross(Eigen::Vector3d::UnitY()).normalized(), e2 = u.cross(e1);
      const Eigen::Vector3d p_meas =
          p_c_p + s_rng * n01(rng) * u + s_lat * n01(rng) * e1 + s_lat * n01(rng) * e2;
      const Eigen::Matrix3d r_c_p = r_b_c.transpose() * r_w_b.transpose() * r_w_p;
      const Eigen::Vector3d w(s_rot * n01(rng), s_rot * n01(rng), s_rot * n01(rng));
      const Eigen::Matrix3d r_meas =
          Eigen::AngleAxisd(
              w.norm(), w.norm() > 0 ? Eigen::Vector3d(w.normalized()) : Eigen::Vector3d::UnitX())
              .toRotationMatrix() *
          r_c_p;
      auto* pose = d.mutable_t_c_o();
      pose->mutable_p_m()->set_x(p_meas.x());
      pose->mutable_p_m()->set_y(p_meas.y());
      pose->mutable_p_m()->set_z(p_meas.z());
      const Eigen::Quaterniond q(r_meas);
      pose->mutable_q()->set_w(q.w());
      pose->mutable_q()->set_x(q.x());
      pose->mutable_q()->set_y(q.y());
      pose->mutable_q()->set_z(q.z());
      const Eigen::Matrix3d pc = s_rng * s_rng * u * u.transpose() +
                                 s_lat * s_lat * (e1 * e1.transpose() + e2 * e2.transpose());
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j)
          d.add_covariance(i < 3 && j < 3 ? pc(i, j) : (i == j ? s_rot * s_rot : 0.0));
      rec.add(d);
    }
    if (step % 20 == 0) {  // DVL 5 Hz
      triton::hw::DvlVelocity m;
      m.mutable_header()->set_stamp_s(ts);
      m.set_bottom_lock(true);
      Eigen::Vector3d vm = (1 + tr.dvl_scale) * (rz(tr.dvl_yaw_rad) * v);
      vm.head<2>() += tr.dvl_bias_mps;
      vm += 0.01 * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      if (step % 1000 == 500 && tr.noise > 0)
        vm.x() += 0.2;  // a spike
      m.mutable_v_b_mps()->set_x(vm.x());
      m.mutable_v_b_mps()->set_y(vm.y());
      m.mutable_v_b_mps()->set_z(vm.z());
      m.set_sigma_mps(0.01);
      rec.add(m);
    }
    if (step % 5 == 0) {  // AHRS 20 Hz
      triton::hw::AhrsAttitude m;
      m.mutable_header()->set_stamp_s(ts);
      m.set_yaw_rad(
          triton::geometry::wrap_pi(yaw_true(ts) + tr.ahrs_offset_rad + 1 * kDeg * n01(rng)));
      m.mutable_omega_b_radps()->set_z(yaw_rate(ts) + 0.0017 * n01(rng));
      m.set_sigma_yaw_rad(1 * kDeg);
      rec.add(m);
    }
    p_w_b += h * (r_w_b * v);
  }
  return rec;
}

TEST(HeadingCalibration, RecoversKnownOffsetsFromASyntheticRun) {
  const Truth tr;
  const auto rec = simulate(tr, 11);
  const tc::HeadingCalibrator cal(config(), mount(), 0.0005);
  const auto est = cal.estimate(rec);
  const auto& c = est.calibration;
  const double dvl_err = (c.alignment().dvl_yaw_rad() - tr.dvl_yaw_rad) / kDeg;
  const double ahrs_err = (c.alignment().ahrs_heading_offset_rad() - tr.ahrs_offset_rad) / kDeg;
  std::printf(
      "DVL yaw %+.3f deg (true %+.3f, sigma %.3f), AHRS offset %+.3f deg (true %+.3f, sigma "
      "%.3f); %u+%u legs, %u points, track residual %.1f mm, scale %+.2f %%\n",
      c.alignment().dvl_yaw_rad() / kDeg, tr.dvl_yaw_rad / kDeg, c.dvl_yaw_sigma_rad() / kDeg,
      c.alignment().ahrs_heading_offset_rad() / kDeg, tr.ahrs_offset_rad / kDeg,
      c.ahrs_heading_offset_sigma_rad() / kDeg, c.surge_legs(), c.sway_legs(), c.track_points(),
      1e3 * c.track_residual_m(), 100 * c.dvl_scale_vs_camera());
  EXPECT_LT(std::abs(dvl_err), 0.1);
  EXPECT_LT(std::abs(ahrs_err), 0.1);
  EXPECT_EQ(c.surge_legs(), 40u);
  EXPECT_EQ(c.sway_legs(), 24u);
  // The scale (a nuisance here: the camera's ranges are no better) comes out near it.
  EXPECT_NEAR(c.dvl_scale_vs_camera(), tr.dvl_scale, 0.01);
  // The stated sigmas cover the errors and are not wildly pessimistic.
  EXPECT_LT(std::abs(dvl_err), 3 * c.dvl_yaw_sigma_rad() / kDeg + 0.02);
  EXPECT_LT(c.dvl_yaw_sigma_rad() / kDeg, 0.3);
  EXPECT_LT(c.track_residual_m(), 0.03);
  EXPECT_NEAR(c.heading_mean_range_m(), tr.standoff_m, 0.3);

  // Other offsets, other signs: the estimate follows them (it is not a constant).
  Truth t2;
  t2.dvl_yaw_rad = -1.1 * kDeg;
  t2.ahrs_offset_rad = 1.5 * kDeg;
  t2.dvl_bias_mps = {-0.003, 0.002};
  const auto c2 = cal.estimate(simulate(t2, 12)).calibration;
  EXPECT_NEAR(c2.alignment().dvl_yaw_rad() / kDeg, -1.1, 0.1);
  EXPECT_NEAR(c2.alignment().ahrs_heading_offset_rad() / kDeg, 1.5, 0.1);
}

TEST(HeadingCalibration, TheCameraMountIsTheReferenceOfB) {
  // A camera believed turned 0.5 deg about z_B (its mount's pitch: about y_C, which is z_B)
  // turns the B it realises by -0.5 deg: the DVL's yaw in it is 0.5 deg less, the AHRS
  // offset 0.5 deg more (exact sensors). B is the camera's.
  Truth tr;
  tr.noise = 0;
  const auto rec = simulate(tr, 13);
  const auto c0 = tc::HeadingCalibrator(config(), mount()).estimate(rec).calibration;
  EXPECT_NEAR(c0.alignment().dvl_yaw_rad(), tr.dvl_yaw_rad, 0.005 * kDeg);
  EXPECT_NEAR(c0.alignment().ahrs_heading_offset_rad(), tr.ahrs_offset_rad, 0.005 * kDeg);
  auto m = mount();
  m.set_pitch_rad(m.pitch_rad() + 0.5 * kDeg);
  const auto c = tc::HeadingCalibrator(config(), m).estimate(rec).calibration;
  EXPECT_NEAR(c.alignment().dvl_yaw_rad() - tr.dvl_yaw_rad, -0.5 * kDeg, 0.01 * kDeg);
  EXPECT_NEAR(c.alignment().ahrs_heading_offset_rad() - tr.ahrs_offset_rad, 0.5 * kDeg,
              0.01 * kDeg);
  // Turned about the line of sight (the mount's yaw, about z_C = x_B), neither moves.
  m = mount();
  m.set_yaw_rad(m.yaw_rad() + 0.5 * kDeg);
  const auto c2 = tc::HeadingCalibrator(config(), m).estimate(rec).calibration;
  EXPECT_NEAR(c2.alignment().dvl_yaw_rad(), tr.dvl_yaw_rad, 0.01 * kDeg);
  EXPECT_NEAR(c2.alignment().ahrs_heading_offset_rad(), tr.ahrs_offset_rad, 0.01 * kDeg);
}

TEST(HeadingCalibration, RefusesRunsThatLackWhatItNeeds) {
  const tc::HeadingCalibrator cal(config(), mount());
  auto refused = [&](const tc::HeadingRecording& rec, const std::string& says) {
    try {
      cal.estimate(rec);
      ADD_FAILURE() << "accepted; expected: " << says;
    } catch (const tc::CalibrationError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  refused(tc::HeadingRecording{}, "DVL");
  Truth no_sway;
  no_sway.sway = false;
  refused(simulate(no_sway, 1), "0 sway legs");
  Truth no_surge;
  no_surge.surge = false;
  refused(simulate(no_surge, 2), "0 surge legs");
  Truth blind;
  blind.panel_seen = false;
  refused(simulate(blind, 3), "no panel detections");
  // Seen, but only from afar: the track is there, the heading is not.
  Truth far;
  far.standoff_m = 2.6;
  auto cfg = config();
  cfg.set_track_max_range_m(5.0);
  try {
    tc::HeadingCalibrator(cfg, mount()).estimate(simulate(far, 4));
    ADD_FAILURE() << "accepted a run without detections within heading_max_range_m";
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("for the heading"), std::string::npos) << e.what();
  }
}

TEST(HeadingCalibration, ConfigChecksNameTheField) {
  auto expect_throw = [](const triton::config::HeadingCalibrationConfig& c, const std::string& f) {
    try {
      tc::HeadingCalibrator cal(c, mount());
      ADD_FAILURE() << "accepted; expected an error naming " << f;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  };
  auto c = config();
  c.set_leg_min_speed_mps(-1);
  expect_throw(c, "leg_min_speed_mps");
  c = config();
  c.clear_panel_yaw_w_rad();
  expect_throw(c, "panel_yaw_w_rad");
  c = config();
  c.set_heading_max_range_m(0);
  expect_throw(c, "heading_max_range_m");
  try {
    tc::HeadingCalibrator cal(config(), mount(), -1.0);
    ADD_FAILURE() << "accepted a negative mount sigma";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mount_rotation_sigma_rad"), std::string::npos);
  }
}

TEST(HeadingCalibration, GaussMarkovMeanVariance) {
  // Short span: the process's own variance; long span: 2 tau / T of it.
  EXPECT_NEAR(tc::gauss_markov_mean_variance(1.0, 300, 1e-3), 1.0, 1e-3);
  EXPECT_NEAR(tc::gauss_markov_mean_variance(1.0, 300, 3e6), 2 * 300 / 3e6, 1e-7);
}

// The filter with the alignment set, fed the misaligned sensors, runs as the filter without it
// fed aligned ones; with the alignment at 0 nothing changes.
TEST(HeadingCalibration, TheFilterUndoesTheAlignment) {
  const double dvl_yaw = 0.01, ahrs_off = -0.02;
  auto nav = triton::config::load<triton::config::NavConfig>(triton::test::source_dir() +
                                                             "/config/vehicle/nav/ekf.pbtxt");
  nav.set_init_mode(triton::config::NavConfig::INIT_TANK);
  auto aligned = nav;
  aligned.mutable_sensor_alignment()->set_dvl_yaw_rad(dvl_yaw);
  aligned.mutable_sensor_alignment()->set_ahrs_heading_offset_rad(ahrs_off);
  triton::nav::Ekf clean(nav), corrected(aligned);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    const double yaw = 0.3 + 0.01 * std::sin(t);
    triton::hw::AhrsAttitude a;
    a.mutable_header()->set_stamp_s(t);
    a.set_yaw_rad(yaw);
    a.set_sigma_yaw_rad(0.0175);
    triton::hw::AhrsAttitude a_off = a;
    a_off.set_yaw_rad(yaw + ahrs_off);
    triton::nav::NavInputs in_clean, in_off;
    in_clean.ahrs.push_back(a);
    in_off.ahrs.push_back(a_off);
    if (k % 4 == 0) {
      const Eigen::Vector3d v(0.2 + 0.01 * n01(rng), 0.05 + 0.01 * n01(rng), 0.0);
      const Eigen::Vector3d vm = rz(dvl_yaw) * v;
      triton::hw::DvlVelocity d;
      d.mutable_header()->set_stamp_s(t);
      d.set_bottom_lock(true);
      d.mutable_v_b_mps()->set_x(v.x());
      d.mutable_v_b_mps()->set_y(v.y());
      d.mutable_v_b_mps()->set_z(v.z());
      triton::hw::DvlVelocity d_off = d;
      d_off.mutable_v_b_mps()->set_x(vm.x());
      d_off.mutable_v_b_mps()->set_y(vm.y());
      in_clean.dvl.push_back(d);
      in_off.dvl.push_back(d_off);
    }
    if (k == 1) {
      triton::nav::VisionPanelMeasurement v;
      v.stamp_s = t;
      v.p_c_p_m = Eigen::Vector3d(0.1, 0.0, 2.0);
      v.r_c_p = Eigen::Matrix3d::Identity();
      v.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
      clean.add_vision(v);
      corrected.add_vision(v);
    }
    const auto oc = clean.update(in_clean, t);
    const auto oo = corrected.update(in_off, t);
    ASSERT_NEAR(oc.nav.yaw_rad(), oo.nav.yaw_rad(), 1e-9) << t;
  }
  EXPECT_LT((clean.state() - corrected.state()).norm(), 1e-9);
  EXPECT_GT(clean.state().segment<3>(0).norm(), 0.0);
  // Out of range: named.
  auto bad = nav;
  bad.mutable_sensor_alignment()->set_dvl_yaw_rad(0.5);
  EXPECT_THROW(triton::nav::Ekf e(bad), std::invalid_argument);
}

}  // namespace
