// Each sensor's rate, noise, bias and dropout match its config within
// statistical bounds; USBL fixes carry their measurement time and arrive
// 2-10 s later, in order. The sea-trial error models (SensorErrors.*) do what
// their config says, also within statistical bounds, and are off by default.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sim_test_util.hpp"
#include "triton/geometry.hpp"

namespace ts = triton::sim;
using triton::sim::testing::scenario;

namespace {
struct Stats {
  double n = 0, s = 0, ss = 0;
  void add(double x) {
    n += 1;
    s += x;
    ss += x * x;
  }
  double mean() const { return s / n; }
  double sd() const { return std::sqrt(ss / n - mean() * mean()); }
};

triton::config::SimConfig still_tank() {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);  // hover in place
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  return cfg;
}
}  // namespace

TEST(Sensors, NavigationSensorsMatchRateNoiseAndBias) {
  const auto cfg = still_tank();
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 11);
  const double T = 200;
  Stats dvl[3], yaw, roll, depth, rate;
  std::size_t n_dvl = 0, n_ahrs = 0, n_depth = 0, n_arm = 0;
  for (int k = 0; k < 2000; ++k) {
    const auto out = sim.step(T / 2000);
    const auto& s = sim.body();
    const ts::Vec3 e = triton::geometry::rpy_zyx(s.q_w_b.toRotationMatrix());
    for (const auto& m : out.dvl) {
      ASSERT_TRUE(m.bottom_lock() || cfg.dvl().dropout_probability() > 0);
      if (!m.bottom_lock()) {
        continue;
      }
      dvl[0].add(m.v_b_mps().x() - s.v_b.x() - sim.dvl().bias().x());
      dvl[1].add(m.v_b_mps().y() - s.v_b.y() - sim.dvl().bias().y());
      dvl[2].add(m.v_b_mps().z() - s.v_b.z() - sim.dvl().bias().z());
      EXPECT_NEAR(m.altitude_m(), cfg.seabed_depth_m() - s.p_w.z(), 0.05);
    }
    for (const auto& m : out.ahrs) {
      yaw.add(triton::geometry::wrap_pi(m.yaw_rad() - e.z() - sim.ahrs().yaw_bias_rad()));
      roll.add(m.roll_rad() - e.x());
      rate.add(m.omega_b_radps().z() - s.w_b.z());
    }
    for (const auto& m : out.depth) {
      depth.add(m.depth_m() - s.p_w.z() - sim.depth_sensor().bias_m());
    }
    n_dvl += out.dvl.size();
    n_ahrs += out.ahrs.size();
    n_depth += out.depth.size();
    n_arm += out.arm_state.size();
  }
  // Rates: one message per period (+-1).
  EXPECT_NEAR(static_cast<double>(n_dvl), T * cfg.dvl().rate_hz(), 1.5);
  EXPECT_NEAR(static_cast<double>(n_ahrs), T * cfg.ahrs().rate_hz(), 1.5);
  EXPECT_NEAR(static_cast<double>(n_depth), T * cfg.depth().rate_hz(), 1.5);
  EXPECT_NEAR(static_cast<double>(n_arm), T * cfg.arm().state_rate_hz(), 1.5);
  // Noise: sample sd within 10 % (N >= 900 gives ~2.4 % standard error); mean ~ 0 after bias.
  for (auto& d : dvl) {
    EXPECT_NEAR(d.sd(), cfg.dvl().sigma_mps(), 0.1 * cfg.dvl().sigma_mps());
    EXPECT_NEAR(d.mean(), 0, 4 * cfg.dvl().sigma_mps() / std::sqrt(d.n));
  }
  EXPECT_NEAR(yaw.sd(), cfg.ahrs().sigma_yaw_rad(), 0.1 * cfg.ahrs().sigma_yaw_rad());
  EXPECT_NEAR(yaw.mean(), 0, 4 * cfg.ahrs().sigma_yaw_rad() / std::sqrt(yaw.n));
  EXPECT_NEAR(roll.sd(), cfg.ahrs().sigma_rp_rad(), 0.1 * cfg.ahrs().sigma_rp_rad());
  EXPECT_NEAR(rate.sd(), cfg.ahrs().sigma_rate_radps(), 0.1 * cfg.ahrs().sigma_rate_radps());
  EXPECT_NEAR(depth.sd(), cfg.depth().sigma_m(), 0.1 * cfg.depth().sigma_m());
  // Biases are real (drawn per run) and not absurd.
  EXPECT_NE(sim.dvl().bias().x(), 0.0);
  EXPECT_LT(std::abs(sim.ahrs().yaw_bias_rad()), 5 * cfg.ahrs().bias_yaw_sigma_rad());
}

TEST(Sensors, DropoutProbabilityAndSwitch) {
  auto cfg = still_tank();
  cfg.mutable_dvl()->set_dropout_probability(0.3);
  cfg.mutable_depth()->set_enabled(false);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 12);
  std::size_t lost = 0, total = 0, depth = 0;
  for (int k = 0; k < 400; ++k) {
    const auto out = sim.step(0.5);
    for (const auto& m : out.dvl) {
      ++total;
      lost += m.bottom_lock() ? 0 : 1;
    }
    depth += out.depth.size();
    if (k == 200) {
      sim.dvl().set_enabled(false);
    }
  }
  EXPECT_EQ(depth, 0u);
  EXPECT_NEAR(static_cast<double>(total), 100.5 * 5, 3);  // stops when switched off
  EXPECT_NEAR(static_cast<double>(lost) / static_cast<double>(total), 0.3, 0.06);
}

TEST(Sensors, UsblFixesNoiseStampsAndDelay) {
  auto cfg = scenario("sea");
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 13);
  const double T = 1800;
  Stats err[3];
  std::size_t veh = 0, pan = 0, delivered = 0;
  double last_received = -1;
  for (int k = 0; k < 3600; ++k) {
    const auto out = sim.step(T / 3600);
    for (const auto& f : out.usbl_surface) {
      // Stamped with the measurement time: the step in which it was measured.
      EXPECT_LE(f.header().stamp_s(), sim.time_s() + 1e-9);
      EXPECT_GT(f.header().stamp_s(), sim.time_s() - T / 3600 - 1e-9);
      if (f.role() == triton::hw::TRANSPONDER_VEHICLE) {
        ++veh;
        err[0].add(f.p_w_m().x() - sim.body().p_w.x());
        err[1].add(f.p_w_m().y() - sim.body().p_w.y());
        err[2].add(f.p_w_m().z() - sim.body().p_w.z());
      } else {
        ++pan;
        EXPECT_EQ(f.transponder_id(), cfg.usbl().panel_id());
      }
    }
    for (const auto& f : out.usbl_delivered) {
      ++delivered;
      const double delay = f.received_s() - f.header().stamp_s();
      EXPECT_GE(delay, cfg.usbl().min_delay_s() - 1e-9);
      EXPECT_GE(f.received_s(), last_received);  // in order
      last_received = f.received_s();
      EXPECT_LE(f.received_s(), sim.time_s() + 1e-9);
    }
  }
  const double p = 1 - cfg.usbl().dropout_probability();
  const double nv = T / cfg.usbl().vehicle_period_s();
  EXPECT_NEAR(static_cast<double>(veh), p * nv, 4 * std::sqrt(nv * p * (1 - p)));
  EXPECT_NEAR(static_cast<double>(pan), p * T / cfg.usbl().panel_period_s(), 25);
  for (auto& e : err) {
    // The vehicle moves a little during a step: bound with that slack.
    EXPECT_NEAR(e.sd(), cfg.usbl().sigma_m(), 0.1 * cfg.usbl().sigma_m());
  }
  EXPECT_GE(delivered + 10, veh + pan);  // all but the last few seconds' fixes arrived
}

TEST(Sensors, UsblDelayIsUniformBetweenBounds) {
  ts::UsblDelay d(2, 10, 99);
  for (int i = 0; i < 2000; ++i) {
    triton::hw::UsblFix f;
    f.mutable_header()->set_stamp_s(i * 100.0);  // far apart: order never binds
    d.push(f);
  }
  Stats s;
  double lo = 1e9, hi = -1e9;
  for (const auto& f : d.pop_due(1e9)) {
    const double x = f.received_s() - f.header().stamp_s();
    s.add(x);
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  EXPECT_EQ(s.n, 2000);
  EXPECT_GE(lo, 2);
  EXPECT_LE(hi, 10);
  EXPECT_NEAR(s.mean(), 6, 0.2);
  EXPECT_NEAR(s.sd(), 8 / std::sqrt(12.0), 0.1);
  EXPECT_THROW(ts::UsblDelay(5, 2, 1), std::invalid_argument);
}

// ---- Sea-trial error models ----

namespace {
constexpr double kDeg = M_PI / 180;

// Binomial count bound: |k - n p| <= 4 sd (+1 for small n p).
void expect_binomial(std::size_t k, std::size_t n, double p) {
  const double nd = static_cast<double>(n);
  EXPECT_NEAR(static_cast<double>(k), nd * p, 4 * std::sqrt(nd * p * (1 - p)) + 1)
      << k << " of " << n << " at p = " << p;
}

// The tank's panel, and a point behind its structure at distance d (the shelf is in front).
struct PanelFixture {
  triton::config::SimConfig cfg = scenario("tank");
  ts::Panel panel{cfg.panel(), cfg.docking()};
  ts::Pose T_w_p = ts::to_pose(cfg.panel().pose_w());
  ts::Vec3 behind_w(double d) const {
    return T_w_p * ts::Vec3(-cfg.panel().structure_depth_m() - d, 0, 0);
  }
};

triton::config::SimAhrs quiet_ahrs() {
  triton::config::SimAhrs c;
  c.set_sigma_rp_rad(0);
  c.set_sigma_yaw_rad(0);
  c.set_bias_yaw_sigma_rad(0);
  c.set_sigma_rate_radps(0);
  return c;
}
}  // namespace

TEST(SensorErrors, AhrsHeadingGaussMarkovHasSigmaAndCorrelationTime) {
  PanelFixture f;
  auto c = quiet_ahrs();
  c.set_rate_hz(1);
  c.set_heading_gm_sigma_rad(0.02);
  c.set_heading_gm_tau_s(120);
  ts::AhrsSensor ahrs(c, 21);
  ts::BodyState s;
  s.p_w = f.behind_w(1000);
  // 2e5 s = 830 correlation times: sd within ~2.5 % (1 sigma), rho(tau) within ~0.035.
  std::vector<double> e;
  for (int k = 0; k < 200000; ++k) {
    const auto m = ahrs.sample(k, s, f.T_w_p, f.panel);
    ASSERT_TRUE(m.has_value());
    e.push_back(m->yaw_rad());
  }
  Stats st;
  for (double x : e) {
    st.add(x);
  }
  EXPECT_NEAR(st.sd(), 0.02, 0.1 * 0.02);
  EXPECT_NEAR(st.mean(), 0, 0.004);  // ~4 sigma of the mean over 830 correlation times
  // Sample autocorrelation at lag L samples (1 Hz: L s).
  auto rho = [&](std::size_t lag) {
    double num = 0;
    for (std::size_t k = 0; k + lag < e.size(); ++k) {
      num += (e[k] - st.mean()) * (e[k + lag] - st.mean());
    }
    return num / static_cast<double>(e.size() - lag) / (st.sd() * st.sd());
  };
  EXPECT_NEAR(rho(120), std::exp(-1.0), 0.1);  // at tau: e^-1
  EXPECT_NEAR(rho(12), std::exp(-0.1), 0.05);  // at tau / 10
  EXPECT_LT(std::abs(rho(600)), 0.1);          // at 5 tau: e^-5 ~ 0
  RecordProperty("rho_at_tau", std::to_string(rho(120)));
  RecordProperty("sd_rad", std::to_string(st.sd()));
}

TEST(SensorErrors, MagneticDisturbanceIsDegreesNearThePanelAndGoneAt10m) {
  PanelFixture f;
  auto c = quiet_ahrs();
  c.set_magnetic_amplitude_rad(3 * kDeg);
  c.set_magnetic_r0_m(1.0);
  EXPECT_NEAR(f.panel.distance_m(f.T_w_p.inverse() * f.behind_w(1.0)), 1.0, 1e-9);
  EXPECT_NEAR(f.panel.distance_m(f.T_w_p.inverse() * f.behind_w(10.0)), 10.0, 1e-9);
  EXPECT_EQ(f.panel.distance_m(ts::Vec3(-0.1, 0, 0)), 0.0);  // inside the structure
  int positive = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    ts::AhrsSensor ahrs(c, seed);
    const double amp = ahrs.magnetic_amplitude_rad();
    EXPECT_NEAR(std::abs(amp), 3 * kDeg, 1e-12);
    positive += amp > 0 ? 1 : 0;
    ts::BodyState s;
    s.q_w_b = Eigen::AngleAxisd(0.7, ts::Vec3::UnitZ());  // heading plays no part
    double t = 0;
    for (double d : {0.5, 1.0, 2.0, 10.0}) {
      s.p_w = f.behind_w(d);
      const auto m = ahrs.sample(t, s, f.T_w_p, f.panel);
      t += 1;
      ASSERT_TRUE(m.has_value());
      const double err = triton::geometry::wrap_pi(m->yaw_rad() - 0.7);
      EXPECT_NEAR(err, amp * std::pow(1.0 / std::max(d, 1.0), 3), 1e-9) << d;
      if (d <= 1.0) {
        EXPECT_NEAR(std::abs(err), 3 * kDeg, 1e-9);  // degrees within r0
      }
      if (d >= 10.0) {
        EXPECT_LT(std::abs(err), 0.01 * kDeg);  // ~0 at 10 m
      }
    }
  }
  EXPECT_GT(positive, 2);  // the sign is drawn per run: both appear in 20 runs
  EXPECT_LT(positive, 18);
}

TEST(SensorErrors, AhrsMountingMisalignmentOffsetsAttitudeAndRates) {
  PanelFixture f;
  auto c = quiet_ahrs();
  c.set_mount_sigma_rad(0.5 * kDeg);
  ts::AhrsSensor ahrs(c, 5);
  const ts::Vec3 rpy = ahrs.mount_rpy_rad();
  EXPECT_GT(rpy.cwiseAbs().minCoeff(), 0.0);
  EXPECT_LT(rpy.cwiseAbs().maxCoeff(), 5 * 0.5 * kDeg);
  ts::BodyState s;
  s.p_w = f.behind_w(1000);
  s.w_b = ts::Vec3(0, 0, 0.2);
  const auto m = ahrs.sample(0, s, f.T_w_p, f.panel);
  ASSERT_TRUE(m.has_value());
  // Level vehicle heading north: the AHRS reports its own mounting angles.
  EXPECT_NEAR(m->roll_rad(), rpy.x(), 1e-12);
  EXPECT_NEAR(m->pitch_rad(), rpy.y(), 1e-12);
  EXPECT_NEAR(m->yaw_rad(), rpy.z(), 1e-12);
  const ts::Vec3 w_s = triton::geometry::rot_zyx(rpy.x(), rpy.y(), rpy.z()).transpose() * s.w_b;
  EXPECT_NEAR(m->omega_b_radps().x(), w_s.x(), 1e-12);
  EXPECT_NEAR(m->omega_b_radps().y(), w_s.y(), 1e-12);
  EXPECT_GT(std::abs(m->omega_b_radps().x()) + std::abs(m->omega_b_radps().y()), 0.0);
}

TEST(SensorErrors, UsblOutlierFractionWithinBinomialBounds) {
  auto c = scenario("sea").usbl();
  c.set_enabled(true);
  c.set_dropout_probability(0);
  c.set_sigma_m(0.1);
  c.set_sigma_per_range(0);
  c.set_outlier_probability(0.04);
  c.set_outlier_m(5);
  ts::UsblHead head(c, 31);
  const ts::Vec3 veh(20, 10, 4), pan(0, 0, 5);
  std::size_t n = 0, out = 0;
  double smallest = 1e9, largest = 0;
  for (int k = 1; k <= 20000; ++k) {
    for (const auto& f : head.sample(k * c.vehicle_period_s(), veh, pan)) {
      if (f.role() != triton::hw::TRANSPONDER_VEHICLE) {
        continue;
      }
      ++n;
      const double e = (ts::Vec3(f.p_w_m().x(), f.p_w_m().y(), f.p_w_m().z()) - veh).norm();
      if (e > 1.5) {  // 0.1 m noise: 15 sigma; outliers are >= 2.5 m
        ++out;
        smallest = std::min(smallest, e);
        largest = std::max(largest, e);
      }
    }
  }
  EXPECT_EQ(n, 20000u);
  expect_binomial(out, n, 0.04);
  EXPECT_GT(smallest, 2.5 - 0.6);
  EXPECT_LT(largest, 7.5 + 0.6);
}

TEST(SensorErrors, UsblSigmaGrowsWithRange) {
  auto c = scenario("sea").usbl();
  c.set_enabled(true);
  c.set_dropout_probability(0);
  c.set_sigma_m(0.1);
  c.set_sigma_per_range(0.01);
  ts::UsblHead head(c, 32);
  const ts::Vec3 h = ts::to_vec(c.head_w_m());
  const ts::Vec3 veh = h + ts::Vec3(120, -160, 0);  // 200 m slant range
  Stats e[3];
  for (int k = 1; k <= 3000; ++k) {
    for (const auto& f : head.sample(k * c.vehicle_period_s(), veh, h + ts::Vec3(1, 0, 0))) {
      if (f.role() == triton::hw::TRANSPONDER_VEHICLE) {
        EXPECT_NEAR(f.sigma_m(), 2.1, 1e-9);
        e[0].add(f.p_w_m().x() - veh.x());
        e[1].add(f.p_w_m().y() - veh.y());
        e[2].add(f.p_w_m().z() - veh.z());
      }
    }
  }
  for (auto& s : e) {
    EXPECT_NEAR(s.sd(), 2.1, 0.1 * 2.1);
  }
}

TEST(SensorErrors, UsblHeadCalibrationAndSoundSpeedMoveFixesAsDrawn) {
  auto c = scenario("sea").usbl();
  c.set_enabled(true);
  c.set_dropout_probability(0);
  c.set_sigma_m(0);
  c.set_sigma_per_range(0);
  c.set_sound_speed_mps(1500);
  c.set_true_sound_speed_min_mps(1480);
  c.set_true_sound_speed_max_mps(1530);
  double lo = 1e9, hi = 0;
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    ts::UsblHead head(c, seed);
    const double ct = head.true_sound_speed_mps();
    EXPECT_GE(ct, 1480);
    EXPECT_LE(ct, 1530);
    EXPECT_NEAR(head.range_scale(), 1500 / ct, 1e-15);
    lo = std::min(lo, ct);
    hi = std::max(hi, ct);
    const ts::Vec3 h = ts::to_vec(c.head_w_m());
    const ts::Vec3 veh = h + ts::Vec3(30, 40, 5);
    const auto fixes = head.sample(c.vehicle_period_s(), veh, h);
    ASSERT_FALSE(fixes.empty());
    const ts::Vec3 q(fixes[0].p_w_m().x(), fixes[0].p_w_m().y(), fixes[0].p_w_m().z());
    // Slant range scaled by assumed / true, direction kept.
    EXPECT_NEAR((q - h).norm() / (veh - h).norm(), 1500 / ct, 1e-12);
    EXPECT_NEAR((q - h).normalized().dot((veh - h).normalized()), 1, 1e-12);
  }
  EXPECT_GT(hi - lo, 25);  // spread over the range, not a constant

  c.set_true_sound_speed_min_mps(0);
  c.set_true_sound_speed_max_mps(0);
  c.set_head_yaw_sigma_rad(0.5 * kDeg);
  c.set_head_position_sigma_m(0.2);
  ts::UsblHead head(c, 7);
  EXPECT_EQ(head.range_scale(), 1.0);
  EXPECT_EQ(head.true_sound_speed_mps(), 1500);
  const double b = head.head_yaw_bias_rad();
  const ts::Vec3 off = head.head_offset_w_m();
  EXPECT_GT(std::abs(b), 0.0);
  EXPECT_LT(std::abs(b), 5 * 0.5 * kDeg);
  EXPECT_GT(off.norm(), 0.0);
  EXPECT_LT(off.cwiseAbs().maxCoeff(), 5 * 0.2);
  const ts::Vec3 h = ts::to_vec(c.head_w_m());
  const ts::Vec3 veh = h + ts::Vec3(30, 40, 5);
  const auto fixes = head.sample(c.vehicle_period_s(), veh, h);
  ASSERT_FALSE(fixes.empty());
  const ts::Vec3 q(fixes[0].p_w_m().x(), fixes[0].p_w_m().y(), fixes[0].p_w_m().z());
  // Measured from the true head, rotated by the bias about z_W, referred to head_w_m.
  const ts::Vec3 rel = veh - (h + off);
  const ts::Vec3 want = h + Eigen::AngleAxisd(b, ts::Vec3::UnitZ()) * rel;
  EXPECT_NEAR((q - want).norm(), 0, 1e-9);
  const double bearing_err = triton::geometry::wrap_pi(std::atan2(q.y() - h.y(), q.x() - h.x()) -
                                                       std::atan2(rel.y(), rel.x()));
  EXPECT_NEAR(bearing_err, b, 1e-12);
  EXPECT_NEAR(q.z() - h.z(), rel.z(), 1e-12);  // a rotation about the vertical
}

TEST(SensorErrors, DvlScaleFactorMisalignmentAndSpikeRate) {
  PanelFixture f;
  triton::config::SimDvl c;
  c.set_sigma_mps(0);
  c.set_bias_sigma_mps(0);
  c.set_dropout_probability(0);
  c.set_scale_factor_sigma(0.004);
  c.set_misalignment_yaw_sigma_rad(0.5 * kDeg);
  c.set_spike_probability(0.02);
  c.set_spike_mps(0.3);
  ts::DvlSensor dvl(c, 41);
  const double k = dvl.scale_factor_error(), yaw = dvl.misalignment_yaw_rad();
  EXPECT_GT(std::abs(k), 0.0);
  EXPECT_LT(std::abs(k), 5 * 0.004);
  EXPECT_GT(std::abs(yaw), 0.0);
  ts::BodyState s;
  s.p_w = f.behind_w(100);
  s.v_b = ts::Vec3(0.5, 0.1, 0.05);
  const ts::Vec3 want = (1 + k) * (Eigen::AngleAxisd(yaw, ts::Vec3::UnitZ()) * s.v_b);
  std::size_t n = 0, spikes = 0;
  double smallest = 1e9, largest = 0;
  for (int i = 0; i < 20000; ++i) {
    const auto m = dvl.sample(i / c.rate_hz(), s, s.p_w.z() + 10, f.T_w_p, f.panel);
    ASSERT_TRUE(m.has_value());
    ASSERT_TRUE(m->bottom_lock());
    ++n;
    const double e = (ts::Vec3(m->v_b_mps().x(), m->v_b_mps().y(), m->v_b_mps().z()) - want).norm();
    if (e > 1e-9) {
      ++spikes;
      smallest = std::min(smallest, e);
      largest = std::max(largest, e);
    }
  }
  EXPECT_EQ(n, 20000u);
  expect_binomial(spikes, n, 0.02);
  EXPECT_GE(smallest, 0.15 - 1e-9);
  EXPECT_LE(largest, 0.45 + 1e-9);
  // The speed scale and heading of the velocity: (1 + k) and yaw exactly between spikes.
  EXPECT_NEAR(want.head<2>().norm() / s.v_b.head<2>().norm(), 1 + k, 1e-12);
}

TEST(SensorErrors, DvlLosesLockNearTheStructure) {
  PanelFixture f;
  triton::config::SimDvl c;
  c.set_dropout_probability(0);
  c.set_structure_dropout_distance_m(1.5);
  c.set_structure_dropout_probability(0.5);
  ts::DvlSensor dvl(c, 42);
  ts::BodyState s;
  double t = 0;
  auto run = [&](double d, int pings) {
    s.p_w = f.behind_w(d);
    std::size_t lost = 0;
    for (int i = 0; i < pings; ++i, t += 1 / c.rate_hz()) {
      const auto m = dvl.sample(t, s, s.p_w.z() + 3, f.T_w_p, f.panel);
      EXPECT_TRUE(m.has_value());
      lost += m && !m->bottom_lock() ? 1 : 0;
    }
    return lost;
  };
  EXPECT_EQ(run(3.0, 2000), 0u);  // clear of the structure: the base rate (0)
  expect_binomial(run(1.0, 2000), 2000, 0.5);
  expect_binomial(run(1.4, 2000), 2000, 0.5);
  EXPECT_EQ(run(1.6, 2000), 0u);
}

TEST(SensorErrors, DepthSpikeRateAndSize) {
  triton::config::SimDepth c;
  c.set_sigma_m(0.01);
  c.set_bias_sigma_m(0);
  c.set_spike_probability(0.03);
  c.set_spike_m(0.5);
  ts::DepthSensor depth(c, 51);
  ts::BodyState s;
  s.p_w.z() = 4;
  std::size_t n = 0, spikes = 0, up = 0;
  double smallest = 1e9, largest = 0;
  for (int i = 0; i < 20000; ++i) {
    const auto m = depth.sample(i / c.rate_hz(), s);
    ASSERT_TRUE(m.has_value());
    ++n;
    const double e = m->depth_m() - 4;
    if (std::abs(e) > 0.15) {  // 15 sigma of the noise; spikes are >= 0.25 m
      ++spikes;
      up += e < 0 ? 1 : 0;
      smallest = std::min(smallest, std::abs(e));
      largest = std::max(largest, std::abs(e));
    }
  }
  expect_binomial(spikes, n, 0.03);
  expect_binomial(up, spikes, 0.5);
  EXPECT_GT(smallest, 0.25 - 0.05);
  EXPECT_LT(largest, 0.75 + 0.05);
}

TEST(SensorErrors, SimulatorExposesTheDrawnConstants) {
  auto cfg = still_tank();
  cfg.mutable_usbl()->set_enabled(true);
  {
    // Defaults: every model off, nothing drawn.
    ts::Simulator sim(cfg, ts::testing::assets(cfg), 61);
    const auto d = sim.sensor_deviations();
    EXPECT_EQ(d.ahrs_mount_roll_rad(), 0);
    EXPECT_EQ(d.ahrs_mount_yaw_rad(), 0);
    EXPECT_EQ(d.ahrs_magnetic_amplitude_rad(), 0);
    EXPECT_EQ(d.ahrs_magnetic_r0_m(), 0);
    EXPECT_EQ(d.dvl_scale_factor_error(), 0);
    EXPECT_EQ(d.dvl_misalignment_yaw_rad(), 0);
    EXPECT_EQ(d.usbl_head_yaw_bias_rad(), 0);
    EXPECT_EQ(d.usbl_head_offset_w_m().x(), 0);
    EXPECT_EQ(d.usbl_true_sound_speed_mps(), cfg.usbl().sound_speed_mps());
    EXPECT_EQ(d.usbl_range_scale(), 1);
    EXPECT_EQ(d.ahrs_yaw_bias_rad(), sim.ahrs().yaw_bias_rad());  // the existing biases
    EXPECT_EQ(d.dvl_bias_b_mps().y(), sim.dvl().bias().y());
    EXPECT_EQ(d.depth_bias_m(), sim.depth_sensor().bias_m());
  }
  cfg.mutable_ahrs()->set_mount_sigma_rad(0.5 * kDeg);
  cfg.mutable_ahrs()->set_magnetic_amplitude_rad(3 * kDeg);
  cfg.mutable_ahrs()->set_magnetic_r0_m(1.5);
  cfg.mutable_dvl()->set_scale_factor_sigma(0.003);
  cfg.mutable_dvl()->set_misalignment_yaw_sigma_rad(0.5 * kDeg);
  cfg.mutable_usbl()->set_head_yaw_sigma_rad(0.5 * kDeg);
  cfg.mutable_usbl()->set_head_position_sigma_m(0.2);
  cfg.mutable_usbl()->set_true_sound_speed_min_mps(1480);
  cfg.mutable_usbl()->set_true_sound_speed_max_mps(1530);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 61);
  const auto d = sim.sensor_deviations();
  EXPECT_EQ(d.ahrs_mount_pitch_rad(), sim.ahrs().mount_rpy_rad().y());
  EXPECT_NE(d.ahrs_mount_pitch_rad(), 0);
  EXPECT_EQ(d.ahrs_magnetic_amplitude_rad(), sim.ahrs().magnetic_amplitude_rad());
  EXPECT_NEAR(std::abs(d.ahrs_magnetic_amplitude_rad()), 3 * kDeg, 1e-12);
  EXPECT_EQ(d.ahrs_magnetic_r0_m(), 1.5);
  EXPECT_EQ(d.dvl_scale_factor_error(), sim.dvl().scale_factor_error());
  EXPECT_NE(d.dvl_scale_factor_error(), 0);
  EXPECT_EQ(d.dvl_misalignment_yaw_rad(), sim.dvl().misalignment_yaw_rad());
  EXPECT_EQ(d.usbl_head_yaw_bias_rad(), sim.usbl().head_yaw_bias_rad());
  EXPECT_EQ(d.usbl_head_offset_w_m().z(), sim.usbl().head_offset_w_m().z());
  EXPECT_GE(d.usbl_true_sound_speed_mps(), 1480);
  EXPECT_LE(d.usbl_true_sound_speed_mps(), 1530);
  EXPECT_EQ(d.usbl_assumed_sound_speed_mps(), cfg.usbl().sound_speed_mps());
  EXPECT_NEAR(d.usbl_range_scale(), 1500 / d.usbl_true_sound_speed_mps(), 1e-15);
  // Switching the models on leaves the original streams alone: same biases.
  ts::Simulator plain(still_tank(), ts::testing::assets(cfg), 61);
  EXPECT_EQ(d.ahrs_yaw_bias_rad(), plain.ahrs().yaw_bias_rad());
  EXPECT_EQ(d.dvl_bias_b_mps().x(), plain.dvl().bias().x());
}

TEST(SensorErrors, BadErrorModelValuesAreRejectedNamingTheField) {
  auto expect_rejected = [](triton::config::SimConfig cfg, const std::string& field) {
    try {
      ts::Simulator sim(cfg, ts::testing::assets(cfg), 1);
      ADD_FAILURE() << field << ": bad value accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  auto cfg = still_tank();
  cfg.mutable_ahrs()->set_heading_gm_tau_s(-60);
  expect_rejected(cfg, "heading_gm_tau_s");
  cfg = still_tank();
  cfg.mutable_usbl()->set_outlier_probability(1.5);
  expect_rejected(cfg, "outlier_probability");
  cfg = still_tank();
  cfg.mutable_dvl()->set_structure_dropout_probability(-0.1);
  expect_rejected(cfg, "structure_dropout_probability");
  cfg = still_tank();
  cfg.mutable_depth()->set_spike_m(-1);
  expect_rejected(cfg, "spike_m");
  cfg = still_tank();
  cfg.mutable_usbl()->set_true_sound_speed_min_mps(1530);
  cfg.mutable_usbl()->set_true_sound_speed_max_mps(1480);
  expect_rejected(cfg, "true_sound_speed_min_mps");
}
