// EKF tests: config validation, initialisation, consistency (NEES/NIS),
// delayed USBL handling, outlier gating, counters. Seeded, simulated time.
#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <cstdio>
#include <functional>

#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"
#include "triton_test_nav_truth.hpp"
#include "triton_test_paths.hpp"

namespace tn = triton::nav;
using tn::testing::Tick;
using tn::testing::TruthGen;
using tn::testing::TruthParams;
using triton::config::NavConfig;

namespace {

NavConfig base_config() {
  NavConfig c =
      triton::config::load<NavConfig>(triton::test::source_dir() + "/config/vehicle/nav/ekf.pbtxt");
  return c;
}

using FixCallback = std::function<void(const triton::hw::UsblFix&, tn::UpdateStatus)>;

// Feed one tick through the per-sensor entry points, in time order.
void feed(tn::Ekf& ekf, const Tick& t, const FixCallback& on_fix = {}) {
  for (const auto& f : t.in.usbl) {
    const auto st = ekf.add_usbl(f, f.received_s());
    if (on_fix)
      on_fix(f, st);
  }
  for (const auto& a : t.in.ahrs)
    ekf.add_ahrs(a);
  for (const auto& d : t.in.dvl)
    ekf.add_dvl(d);
  for (const auto& d : t.in.depth)
    ekf.add_depth(d);
  for (const auto& v : t.in.vision)
    ekf.add_vision(v);
}

struct Bounds {
  double lo, hi;
};
// Two-sided 95 % bounds of the mean of n chi-square(dof) samples.
Bounds mean_chi2_bounds(double dof, double n) {
  boost::math::chi_squared d(dof * n);
  return {boost::math::quantile(d, 0.025) / n, boost::math::quantile(d, 0.975) / n};
}

}  // namespace

TEST(NavEkfConfig, ShippedConfigLoadsAndBadValuesNameTheField) {
  NavConfig c = base_config();
  EXPECT_NO_THROW(tn::Ekf{c});
  c.set_history_s(0);
  try {
    tn::Ekf e(c);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("history_s"), std::string::npos) << ex.what();
  }
  c = base_config();
  c.mutable_gate()->set_dvl(-1);
  EXPECT_THROW(tn::Ekf{c}, std::invalid_argument);
  // The schema's range check names file, field and value.
  EXPECT_THROW(triton::config::parse<NavConfig>("history_s: -3", "t.pbtxt"),
               triton::config::ConfigError);
}

TEST(NavEkf, InitialisesFromUsblFixesAndHeadingThenPublishesTelemetry) {
  NavConfig c = base_config();
  c.clear_panel_yaw_prior_rad();
  tn::Ekf ekf(c);
  TruthParams p;
  TruthGen gen(p, 7);
  double t_init = -1;
  for (int i = 0; i < 20 * 40 && !ekf.initialised(); ++i) {
    const Tick t = gen.step();
    feed(ekf, t);
    if (i == 20 * 5) {
      // Both fixes may already be in: without a heading the filter must wait.
      EXPECT_FALSE(ekf.initialised());
      ekf.set_panel_heading(p.panel_yaw_rad + 0.05, 0.1);  // operator command
    }
    if (ekf.initialised())
      t_init = t.t_s;
  }
  ASSERT_TRUE(ekf.initialised());
  EXPECT_GT(t_init, 5.0);
  const auto out = ekf.update({}, ekf.time_s() + 0.1);
  EXPECT_TRUE(out.nav.initialised());
  EXPECT_EQ(out.nav.covariance_size(), 36);
  EXPECT_EQ(out.panel.covariance_size(), 36);
  EXPECT_NEAR(out.panel.yaw_rad(), p.panel_yaw_rad + 0.05 - 2 * M_PI, 1e-6);
  ASSERT_EQ(out.health.sensors_size(), tn::kNumSensors);
  EXPECT_EQ(out.health.sensors(tn::kUsblVehicle).sensor(), "usbl_vehicle");
  // Vehicle ~4 m in front of the panel face (x_P points at the vehicle).
  EXPECT_GT(out.panel.p_p_b_m().x(), 0.0);
  for (int i = 0; i < 20 * 30; ++i)
    feed(ekf, gen.step());
  EXPECT_GE(ekf.health().sensors(tn::kUsblVehicle).accepted(), 5u);
  EXPECT_GE(ekf.health().sensors(tn::kDvl).accepted(), 100u);
}

namespace {

// A USBL fix of `role` at p_w_m, measured at stamp_s and received at received_s.
triton::hw::UsblFix usbl_fix(triton::hw::TransponderRole role, const tn::Vec3& p_w_m,
                             double stamp_s, double received_s) {
  triton::hw::UsblFix f;
  f.set_role(role);
  f.mutable_header()->set_stamp_s(stamp_s);
  f.set_received_s(received_s);
  f.set_sigma_m(1.0);
  f.mutable_p_w_m()->set_x(p_w_m.x());
  f.mutable_p_w_m()->set_y(p_w_m.y());
  f.mutable_p_w_m()->set_z(p_w_m.z());
  return f;
}

// Horizontal error of the vehicle's position at initialisation (initialised from the
// generator's fixes, the first vehicle fix moved by first_fix_offset_m), in units of the
// filter's own 1-sigma of it; and the time it took.
struct InitOutcome {
  double error_m = 0, sigma_m = 0, t_init_s = -1;
};
InitOutcome initialise_with_first_fix_off(NavConfig c, const tn::Vec3& first_fix_offset_m,
                                          std::uint64_t seed) {
  c.set_panel_yaw_prior_rad(M_PI);
  tn::Ekf ekf(c);
  TruthParams p;
  TruthGen gen(p, seed);
  bool first = true;
  InitOutcome out;
  for (int i = 0; i < 20 * 60 && !ekf.initialised(); ++i) {
    Tick t = gen.step();
    for (auto& f : t.in.usbl) {
      if (first && f.role() == triton::hw::TRANSPONDER_VEHICLE) {
        triton::common::Vector3 moved = f.p_w_m();
        moved.set_x(moved.x() + first_fix_offset_m.x());
        moved.set_y(moved.y() + first_fix_offset_m.y());
        moved.set_z(moved.z() + first_fix_offset_m.z());
        *f.mutable_p_w_m() = moved;
        first = false;
      }
    }
    feed(ekf, t);
    if (ekf.initialised()) {
      const auto& s = ekf.state();
      out.error_m = std::hypot(s(tn::kP) - t.truth(tn::kP), s(tn::kP + 1) - t.truth(tn::kP + 1));
      out.sigma_m = std::sqrt(ekf.covariance()(tn::kP, tn::kP));
      out.t_init_s = t.t_s;
    }
  }
  return out;
}

}  // namespace

// One USBL fix is an outlier now and then (harbour multipath). Taken as the start it puts
// the vehicle metres off under the covariance of a good fix; the filter starts only from
// fixes that agree with each other.
TEST(NavEkfInit, AnOutlierAsTheFirstFixDoesNotStartTheFilter) {
  const tn::Vec3 off(6.0, -5.0, 0.0);  // 7.8 m, a multipath fix
  NavConfig single = base_config();
  single.set_init_confirm_fixes(1);
  const InitOutcome taken = initialise_with_first_fix_off(single, off, 21);
  ASSERT_GE(taken.t_init_s, 0);
  EXPECT_GT(taken.error_m, 5.0);  // the former behaviour: the outlier is the start
  EXPECT_GT(taken.error_m, 4 * taken.sigma_m);
  std::printf("first fix taken: error %.2f m, sigma %.2f m, at %.1f s\n", taken.error_m,
              taken.sigma_m, taken.t_init_s);
  for (std::uint64_t seed = 21; seed < 29; ++seed) {
    const InitOutcome o = initialise_with_first_fix_off(base_config(), off, seed);
    ASSERT_GE(o.t_init_s, 0) << seed;
    EXPECT_LT(o.error_m, 3 * o.sigma_m) << seed;
    EXPECT_LT(o.t_init_s, 40.0) << seed;
    std::printf("seed %lu confirmed: error %.2f m, sigma %.2f m, at %.1f s\n",
                static_cast<unsigned long>(seed), o.error_m, o.sigma_m, o.t_init_s);
  }
}

// An acoustic link that queues fixes behind other traffic delivers them 20 s late and more;
// before initialisation such fixes are still used (moved on along the dead-reckoned track),
// where after it the history's 12 s hold.
TEST(NavEkfInit, FixesLaterThanTheHistoryStillStartTheFilter) {
  NavConfig c = base_config();
  c.set_panel_yaw_prior_rad(M_PI);
  tn::Ekf ekf(c);
  const tn::Vec3 p_w_b(-4.0, 0.0, 5.0), p_w_panel(0.0, 0.0, 5.2);
  for (int i = 0; i <= 400; ++i) {  // 40 s at 10 Hz, the vehicle still
    const double t = 0.1 * i;
    triton::hw::AhrsAttitude a;
    a.mutable_header()->set_stamp_s(t);
    a.set_sigma_yaw_rad(0.01);
    ekf.add_ahrs(a);
    triton::hw::DvlVelocity v;
    v.mutable_header()->set_stamp_s(t);
    v.set_bottom_lock(true);
    v.mutable_v_b_mps();
    ekf.add_dvl(v);
    triton::hw::Depth d;
    d.mutable_header()->set_stamp_s(t);
    d.set_depth_m(5.0);
    d.set_sigma_m(0.02);
    ekf.add_depth(d);
  }
  using triton::hw::TRANSPONDER_PANEL;
  using triton::hw::TRANSPONDER_VEHICLE;
  ASSERT_GT(40.0 - 15.0, c.history_s());
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_PANEL, p_w_panel, 9.0, 40.0), 40.0),
            tn::UpdateStatus::kNotInitialised);
  EXPECT_EQ(
      ekf.add_usbl(usbl_fix(TRANSPONDER_PANEL, p_w_panel + tn::Vec3(0.4, 0, 0), 12.0, 40.0), 40.0),
      tn::UpdateStatus::kNotInitialised);
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b, 15.0, 40.0), 40.0),
            tn::UpdateStatus::kNotInitialised);
  EXPECT_EQ(
      ekf.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b + tn::Vec3(0.3, 0, 0), 18.0, 40.0), 40.0),
      tn::UpdateStatus::kInitialised);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).stale(), 0u);
  // Older than init_fix_max_age_s: stale even now.
  tn::Ekf late(c);
  EXPECT_EQ(
      late.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b, 1.0, 1.0 + c.init_fix_max_age_s() + 1),
                    1.0 + c.init_fix_max_age_s() + 1),
      tn::UpdateStatus::kStale);
}

// Before initialisation a vehicle fix is held against the depth sensor, and a panel fix
// against the operator's prior of the panel's position when one is set; a panel fix inside
// that prior starts the filter alone. A prior without a coordinate is refused by name.
TEST(NavEkfInit, FixesAreGatedByDepthAndThePanelPrior) {
  NavConfig c = base_config();
  c.set_panel_yaw_prior_rad(M_PI);
  c.mutable_panel_position_prior()->set_x_m(1.0);
  c.mutable_panel_position_prior()->set_y_m(-1.0);
  c.mutable_panel_position_prior()->set_z_m(5.0);
  c.mutable_panel_position_prior()->set_sigma_m(2.0);
  tn::Ekf ekf(c);
  const tn::Vec3 p_w_b(-4.0, 0.0, 5.0), p_w_panel(0.0, 0.0, 5.2);
  triton::hw::AhrsAttitude a;
  a.mutable_header()->set_stamp_s(1.0);
  a.set_sigma_yaw_rad(0.01);
  ekf.add_ahrs(a);
  triton::hw::Depth d;
  for (int i = 0; i < 10; ++i) {
    d.mutable_header()->set_stamp_s(1.0 + 0.1 * i);
    d.set_depth_m(i == 4 ? 9.0 : 5.0);  // one spike: the median holds
    d.set_sigma_m(0.02);
    ekf.add_depth(d);
  }
  using triton::hw::TRANSPONDER_PANEL;
  using triton::hw::TRANSPONDER_VEHICLE;
  // 4 m shallower than the depth sensor says: refused.
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b - tn::Vec3(0, 0, 4), 1.4, 1.9), 1.9),
            tn::UpdateStatus::kRejectedGate);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).rejected_gate(), 1u);
  // 20 m from the prior: refused.
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_PANEL, tn::Vec3(20, 5, 5), 1.5, 1.9), 1.9),
            tn::UpdateStatus::kRejectedGate);
  // Inside it: the panel's start with no second fix; the vehicle still needs two.
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_PANEL, p_w_panel, 1.6, 1.9), 1.9),
            tn::UpdateStatus::kNotInitialised);
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b, 1.7, 1.9), 1.9),
            tn::UpdateStatus::kNotInitialised);
  EXPECT_EQ(ekf.add_usbl(usbl_fix(TRANSPONDER_VEHICLE, p_w_b + tn::Vec3(0.5, 0, 0), 1.8, 1.9), 1.9),
            tn::UpdateStatus::kInitialised);
  ASSERT_TRUE(ekf.initialised());
  EXPECT_NEAR(ekf.state()(tn::kL), 0.0, 1e-9);
  EXPECT_NEAR(ekf.state()(tn::kP), -3.5, 0.1);

  NavConfig bad = base_config();
  bad.mutable_panel_position_prior()->set_x_m(1.0);
  bad.mutable_panel_position_prior()->set_y_m(1.0);
  try {
    tn::Ekf e(bad);
    FAIL() << "a prior without z_m was accepted";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("panel_position_prior"), std::string::npos) << ex.what();
  }
  bad = base_config();
  bad.set_init_confirm_fixes(4);
  bad.set_init_confirm_window(2);
  EXPECT_THROW(tn::Ekf{bad}, std::invalid_argument);
}

TEST(NavEkf, TankModeInitialisesFromFirstVisionDetection) {
  NavConfig c = base_config();
  c.set_init_mode(NavConfig::INIT_TANK);
  tn::Ekf ekf(c);
  TruthParams p;
  p.p0 = tn::Vec3(0, 0, 0);
  p.l0 = tn::Vec3(3.5, 0.3, 0.1);
  TruthGen gen(p, 3);
  for (int i = 0; i < 40; ++i)
    feed(ekf, gen.step());
  ASSERT_TRUE(ekf.initialised());
  const tn::State x = ekf.state();
  EXPECT_NEAR(x(tn::kL), 3.5, 0.2);
  EXPECT_NEAR(x(tn::kL + 1), 0.3, 0.2);
  EXPECT_NEAR(triton::geometry::wrap_pi(x(tn::kA + 2) - p.panel_yaw_rad), 0.0, 0.1);
  EXPECT_EQ(ekf.counters(tn::kVisionPanel).accepted(), ekf.counters(tn::kVisionPanel).accepted());
  EXPECT_GE(ekf.counters(tn::kVisionPanel).accepted(), 5u);
}

// NEES of the full state and NIS per sensor over Monte Carlo runs stay in
// their 95 % chi-square bounds.
TEST(NavEkf, ConsistencyNeesNisMonteCarlo) {
  const int runs = std::getenv("NAV_RUNS") ? std::atoi(std::getenv("NAV_RUNS")) : 32;
  const double duration_s = 100, check_from_s = 25;
  NavConfig c = base_config();
  c.set_accel_noise(0.02);  // the truth generator's white acceleration
  c.set_position_noise(0);  // the truth generator's sensors have no bias
  std::vector<double> nees_sum;
  std::vector<int> nees_n;
  double nis_dvl = 0, nis_vis = 0, nis_usbl = 0;
  long n_dvl = 0, n_vis = 0, n_usbl = 0;
  for (int r = 0; r < runs; ++r) {
    TruthParams p;
    TruthGen gen(p, 1000 + r);
    std::mt19937_64 prior_rng(5000 + r);
    std::normal_distribution<double> n01(0, 1);
    NavConfig cr = c;
    cr.set_panel_yaw_prior_rad(triton::geometry::wrap_pi(p.panel_yaw_rad + 0.1 * n01(prior_rng)));
    cr.set_panel_yaw_prior_sigma_rad(0.1);
    tn::Ekf ekf(cr);
    int k = 0;
    for (double t = 0; t < duration_s; t += p.dt_s) {
      const Tick tick = gen.step();
      const auto dvl_acc = ekf.counters(tn::kDvl).accepted();
      const auto vis_acc = ekf.counters(tn::kVisionPanel).accepted();
      const auto usbl_acc = ekf.counters(tn::kUsblVehicle).accepted();
      feed(ekf, tick);
      if (!ekf.initialised() || tick.t_s < check_from_s)
        continue;
      if (ekf.counters(tn::kDvl).accepted() > dvl_acc) {
        nis_dvl += ekf.last_nis(tn::kDvl);
        ++n_dvl;
      }
      if (ekf.counters(tn::kVisionPanel).accepted() > vis_acc) {
        nis_vis += ekf.last_nis(tn::kVisionPanel);
        ++n_vis;
      }
      if (ekf.counters(tn::kUsblVehicle).accepted() > usbl_acc) {
        nis_usbl += ekf.last_nis(tn::kUsblVehicle);
        ++n_usbl;
      }
      if (++k % 20 == 0) {  // every 1 s
        const size_t idx = static_cast<size_t>(k / 20);
        if (nees_sum.size() <= idx) {
          nees_sum.resize(idx + 1, 0.0);
          nees_n.resize(idx + 1, 0);
        }
        nees_sum[idx] += tn::nees(tick.truth, ekf.state(), ekf.covariance());
        ++nees_n[idx];
      }
    }
  }
  int inside = 0, total = 0;
  double anees = 0;
  int anees_n = 0;
  for (size_t i = 0; i < nees_sum.size(); ++i) {
    if (nees_n[i] != runs)
      continue;
    const double m = nees_sum[i] / runs;
    const Bounds b = mean_chi2_bounds(tn::kN, runs);
    inside += (m >= b.lo && m <= b.hi) ? 1 : 0;
    ++total;
    anees += nees_sum[i];
    anees_n += nees_n[i];
  }
  ASSERT_GT(total, 40);
  const double frac = static_cast<double>(inside) / total;
  const Bounds ball = mean_chi2_bounds(tn::kN, anees_n);
  std::printf(
      "NEES: %d/%d epochs inside the 95%% bounds of the %d-run mean; overall mean %.2f "
      "(bounds %.2f..%.2f, dof 12)\n",
      inside, total, runs, anees / anees_n, ball.lo, ball.hi);
  EXPECT_GE(frac, 0.85);
  // The overall mean uses ~1000 correlated samples: check against loose bounds.
  EXPECT_GT(anees / anees_n, 12 * 0.7);
  EXPECT_LT(anees / anees_n, 12 * 1.3);
  ASSERT_GT(n_dvl, 100);
  ASSERT_GT(n_vis, 100);
  ASSERT_GT(n_usbl, 50);
  const Bounds bd = mean_chi2_bounds(3, static_cast<double>(n_dvl));
  const Bounds bv = mean_chi2_bounds(6, static_cast<double>(n_vis));
  const Bounds bu = mean_chi2_bounds(3, static_cast<double>(n_usbl));
  std::printf(
      "NIS dvl %.3f [%.3f, %.3f] n=%ld; vision %.3f [%.3f, %.3f] n=%ld; usbl %.3f "
      "[%.3f, %.3f] n=%ld\n",
      nis_dvl / n_dvl, bd.lo, bd.hi, n_dvl, nis_vis / n_vis, bv.lo, bv.hi, n_vis, nis_usbl / n_usbl,
      bu.lo, bu.hi, n_usbl);
  EXPECT_GE(nis_dvl / n_dvl, bd.lo);
  EXPECT_LE(nis_dvl / n_dvl, bd.hi);
  EXPECT_GE(nis_vis / n_vis, bv.lo);
  EXPECT_LE(nis_vis / n_vis, bv.hi);
  EXPECT_GE(nis_usbl / n_usbl, bu.lo);
  EXPECT_LE(nis_usbl / n_usbl, bu.hi);
}

namespace {
// RMS horizontal vehicle position error over a USBL-only run set.
double rms_position_error(NavConfig::DelayMode mode, int runs, double* max_err = nullptr) {
  double se = 0, mx = 0;
  long n = 0;
  for (int r = 0; r < runs; ++r) {
    TruthParams p;
    p.vision = false;
    p.v0 = tn::Vec3(0.4, 0.0, 0.0);
    p.yaw_amp_rad = 1.0;
    p.yaw_period_s = 40;
    TruthGen gen(p, 300 + r);
    NavConfig c = base_config();
    c.set_delay_mode(mode);
    c.set_accel_noise(0.02);
    c.set_position_noise(0);  // the generator's sensors have no bias
    c.set_panel_yaw_prior_rad(p.panel_yaw_rad);
    tn::Ekf ekf(c);
    for (double t = 0; t < 120; t += p.dt_s) {
      const Tick tick = gen.step();
      feed(ekf, tick);
      if (ekf.initialised() && tick.t_s > 30) {
        const double e = (ekf.state().segment<2>(tn::kP) - tick.truth.segment<2>(tn::kP)).norm();
        se += e * e;
        mx = std::max(mx, e);
        ++n;
      }
    }
  }
  if (max_err)
    *max_err = mx;
  return std::sqrt(se / static_cast<double>(n));
}
}  // namespace

TEST(NavEkfDelay, ProjectedAndRefilteredBeatIgnoringTheDelay) {
  const int runs = std::getenv("NAV_DELAY_RUNS") ? std::atoi(std::getenv("NAV_DELAY_RUNS")) : 8;
  double mx_ign, mx_proj, mx_ref;
  const double ign = rms_position_error(NavConfig::DELAY_IGNORE, runs, &mx_ign);
  const double proj = rms_position_error(NavConfig::DELAY_PROJECT, runs, &mx_proj);
  const double ref = rms_position_error(NavConfig::DELAY_REFILTER, runs, &mx_ref);
  std::printf(
      "USBL delay 2-10 s, %d runs x 120 s, vehicle at 0.4 m/s, horizontal position error "
      "RMS / max: ignore %.3f / %.3f m, project %.3f / %.3f m, re-filter %.3f / %.3f m\n",
      runs, ign, mx_ign, proj, mx_proj, ref, mx_ref);
  RecordProperty("rms_ignore_m", std::to_string(ign));
  RecordProperty("rms_project_m", std::to_string(proj));
  RecordProperty("rms_refilter_m", std::to_string(ref));
  EXPECT_LT(proj, ign);
  EXPECT_LT(ref, ign);
  // Re-filtering is exact for the linear model: it must not lose to the projection.
  EXPECT_LE(ref, proj * 1.02);
}

TEST(NavEkfDelay, FixesOlderThanTheHistoryAreDroppedAndCounted) {
  NavConfig c = base_config();
  c.set_panel_yaw_prior_rad(M_PI);
  tn::Ekf ekf(c);
  TruthParams p;
  TruthGen gen(p, 11);
  Tick last;
  for (int i = 0; i < 20 * 40; ++i) {
    last = gen.step();
    feed(ekf, last);
  }
  ASSERT_TRUE(ekf.initialised());
  const auto stale0 = ekf.counters(tn::kUsblVehicle).stale();
  const tn::State before = ekf.state();
  triton::hw::UsblFix f;
  f.set_role(triton::hw::TRANSPONDER_VEHICLE);
  f.mutable_header()->set_stamp_s(last.t_s - c.history_s() - 1.0);
  f.set_received_s(last.t_s);
  f.set_sigma_m(1.0);
  f.mutable_p_w_m()->set_x(100);
  EXPECT_EQ(ekf.add_usbl(f, last.t_s), tn::UpdateStatus::kStale);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).stale(), stale0 + 1);
  EXPECT_TRUE(ekf.state().isApprox(before));
  // Older than one already applied (but inside the history): out of order.
  f.mutable_header()->set_stamp_s(last.t_s - 1.0);
  f.mutable_p_w_m()->set_x(last.truth(tn::kP));
  f.mutable_p_w_m()->set_y(last.truth(tn::kP + 1));
  f.mutable_p_w_m()->set_z(last.truth(tn::kP + 2));
  EXPECT_NE(ekf.add_usbl(f, last.t_s), tn::UpdateStatus::kOutOfOrder);
  f.mutable_header()->set_stamp_s(last.t_s - 1.5);
  const auto ooo0 = ekf.counters(tn::kUsblVehicle).out_of_order();
  EXPECT_EQ(ekf.add_usbl(f, last.t_s), tn::UpdateStatus::kOutOfOrder);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).out_of_order(), ooo0 + 1);
  // NaN and no bottom lock are invalid; a stale DVL sample is stale.
  triton::hw::DvlVelocity d;
  d.mutable_header()->set_stamp_s(last.t_s + 0.01);
  d.set_bottom_lock(true);
  d.mutable_v_b_mps()->set_x(std::nan(""));
  EXPECT_EQ(ekf.add_dvl(d), tn::UpdateStatus::kInvalid);
  d.mutable_v_b_mps()->set_x(0.1);
  d.set_bottom_lock(false);
  EXPECT_EQ(ekf.add_dvl(d), tn::UpdateStatus::kInvalid);
  d.set_bottom_lock(true);
  d.mutable_header()->set_stamp_s(last.t_s - 5);
  EXPECT_EQ(ekf.add_dvl(d), tn::UpdateStatus::kOutOfOrder);
  EXPECT_EQ(ekf.counters(tn::kDvl).invalid(), 2u);
  tn::Ekf fresh(c);  // stale needs no earlier DVL sample
  triton::hw::AhrsAttitude a;
  a.mutable_header()->set_stamp_s(50);
  fresh.add_ahrs(a);
  d.mutable_header()->set_stamp_s(40);
  EXPECT_EQ(fresh.add_dvl(d), tn::UpdateStatus::kStale);
  EXPECT_EQ(fresh.counters(tn::kDvl).stale(), 1u);
  EXPECT_TRUE(ekf.state().allFinite());
}

// A USBL head or driver that freezes sends its last fix again with new stamps. Taken as
// measurements, they hold the estimate back where the vehicle was while it moves on; they
// are refused and counted (`repeated`), after the start and before it (two of them would
// agree and confirm a start), and the fixes after the freeze are used again.
TEST(NavEkfDelay, AFrozenUsblHeadsRepeatedFixesAreRefused) {
  NavConfig c = base_config();
  c.set_panel_yaw_prior_rad(M_PI);
  TruthParams p;
  p.vision = false;                // the USBL and the dead reckoning only
  p.v0 = tn::Vec3(0.3, 0.0, 0.0);  // 18 m in the minute the head is frozen
  {
    tn::Ekf ekf(c);
    TruthGen gen(p, 21);
    Tick last;
    std::optional<triton::common::Vector3> frozen;
    int sent_frozen = 0;
    for (int i = 0; i < 20 * 100; ++i) {
      last = gen.step();
      const bool freeze = last.t_s >= 40 && last.t_s < 100;
      for (auto& f : last.in.usbl) {
        if (f.role() != triton::hw::TRANSPONDER_VEHICLE)
          continue;
        if (!freeze)
          frozen = f.p_w_m();
        else if (frozen) {
          *f.mutable_p_w_m() = *frozen;
          ++sent_frozen;
        }
      }
      const auto accepted = ekf.counters(tn::kUsblVehicle).accepted();
      feed(ekf, last);
      if (freeze) {
        EXPECT_EQ(ekf.counters(tn::kUsblVehicle).accepted(), accepted) << "t = " << last.t_s;
      }
    }
    ASSERT_TRUE(ekf.initialised());
    ASSERT_GE(sent_frozen, 15);
    EXPECT_EQ(ekf.counters(tn::kUsblVehicle).repeated(), static_cast<unsigned>(sent_frozen));
    // Dead-reckoned through the freeze: within 3 sigma of the truth, not held back.
    const auto& x = ekf.state();
    const double err_m =
        std::hypot(x(tn::kP) - last.truth(tn::kP), x(tn::kP + 1) - last.truth(tn::kP + 1));
    const double sigma_m =
        std::sqrt(ekf.covariance()(tn::kP, tn::kP) + ekf.covariance()(tn::kP + 1, tn::kP + 1));
    EXPECT_LT(err_m, 3 * sigma_m) << err_m << " m, sigma " << sigma_m << " m";
    EXPECT_LT(err_m, 2.0);
    // The fixes after the freeze are used again.
    const auto accepted = ekf.counters(tn::kUsblVehicle).accepted();
    for (int i = 0; i < 20 * 30; ++i)
      feed(ekf, gen.step());
    EXPECT_GE(ekf.counters(tn::kUsblVehicle).accepted(), accepted + 5);
  }
  {
    // Frozen from the first fix: no vehicle start from it.
    tn::Ekf ekf(c);
    TruthGen gen(p, 22);
    std::optional<triton::common::Vector3> first;
    for (int i = 0; i < 20 * 60; ++i) {
      Tick t = gen.step();
      for (auto& f : t.in.usbl)
        if (f.role() == triton::hw::TRANSPONDER_VEHICLE) {
          if (!first)
            first = f.p_w_m();
          *f.mutable_p_w_m() = *first;
        }
      feed(ekf, t);
    }
    EXPECT_FALSE(ekf.initialised());
    EXPECT_GE(ekf.counters(tn::kUsblVehicle).repeated(), 10u);
  }
}

// A fix stamped 20 days ahead used to become the vehicle transponder's newest stamp, and every
// genuine fix after it was refused as out of order; a DVL sample stamped an hour ahead moved
// the filter's time there.
TEST(NavEkfDelay, MeasurementsFromTheFutureAreRefusedAndCounted) {
  NavConfig c = base_config();
  c.set_panel_yaw_prior_rad(M_PI);
  tn::Ekf ekf(c);
  TruthParams p;
  TruthGen gen(p, 12);
  Tick last;
  for (int i = 0; i < 20 * 40; ++i) {
    last = gen.step();
    ekf.update(last.in, last.t_s);
  }
  ASSERT_TRUE(ekf.initialised());
  triton::hw::UsblFix f;
  f.set_role(triton::hw::TRANSPONDER_VEHICLE);
  f.mutable_header()->set_stamp_s(last.t_s + 20 * 86400.0);
  f.set_received_s(last.t_s);
  f.set_sigma_m(1.0);
  f.mutable_p_w_m()->set_x(last.truth(tn::kP));
  f.mutable_p_w_m()->set_y(last.truth(tn::kP + 1));
  f.mutable_p_w_m()->set_z(last.truth(tn::kP + 2));
  EXPECT_EQ(ekf.add_usbl(f, last.t_s), tn::UpdateStatus::kFuture);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).future(), 1u);
  // The genuine fixes after it are used.
  const auto accepted0 = ekf.counters(tn::kUsblVehicle).accepted();
  for (int i = 0; i < 20 * 30; ++i) {
    last = gen.step();
    ekf.update(last.in, last.t_s);
  }
  EXPECT_GE(ekf.counters(tn::kUsblVehicle).accepted(), accepted0 + 5);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).out_of_order(), 0u);
  // A DVL sample an hour ahead of the update's time: refused, the filter stays at that time.
  tn::NavInputs in;
  triton::hw::DvlVelocity d;
  d.mutable_header()->set_stamp_s(last.t_s + 3600);
  d.set_bottom_lock(true);
  d.mutable_v_b_mps()->set_x(0.1);
  in.dvl.push_back(d);
  const double t = last.t_s + 0.05;
  const auto out = ekf.update(in, t);
  EXPECT_EQ(ekf.counters(tn::kDvl).future(), 1u);
  EXPECT_DOUBLE_EQ(ekf.time_s(), t);
  EXPECT_EQ(out.health.sensors(tn::kDvl).future(), 1u);
  // The genuine samples after it are used.
  const auto dvl0 = ekf.counters(tn::kDvl).accepted();
  for (int i = 0; i < 20; ++i) {
    last = gen.step();
    ekf.update(last.in, last.t_s);
  }
  EXPECT_GE(ekf.counters(tn::kDvl).accepted(), dvl0 + 3);
  EXPECT_EQ(ekf.counters(tn::kDvl).out_of_order(), 0u);
  // Within max_future_s of its reception a fix is not from the future.
  f.mutable_header()->set_stamp_s(last.t_s + 0.5 * c.max_future_s());
  f.set_received_s(last.t_s);
  EXPECT_NE(ekf.add_usbl(f, last.t_s), tn::UpdateStatus::kFuture);
  EXPECT_EQ(ekf.counters(tn::kUsblVehicle).future(), 1u);
  // The bound is validated.
  c.set_max_future_s(-1);
  EXPECT_THROW(tn::Ekf{c}, std::invalid_argument);
}

TEST(NavEkfGate, TenMetreUsblJumpsRejectedNominalAccepted) {
  int outliers = 0, outliers_rejected = 0, nominal = 0, nominal_accepted = 0;
  uint64_t rejected_before = 0;
  for (int r = 0; r < 8; ++r) {
    TruthParams p;
    p.outlier_prob = 0.15;
    TruthGen gen(p, 900 + r);
    NavConfig c = base_config();
    c.set_accel_noise(0.02);
    c.set_position_noise(0);  // the generator's sensors have no bias
    c.set_panel_yaw_prior_rad(p.panel_yaw_rad);
    tn::Ekf ekf(c);
    for (double t = 0; t < 200; t += p.dt_s) {
      const Tick tick = gen.step();
      feed(ekf, tick, [&](const triton::hw::UsblFix& f, tn::UpdateStatus st) {
        if (f.role() != triton::hw::TRANSPONDER_VEHICLE || f.header().stamp_s() < 30)
          return;
        if (f.transponder_id() == 99) {
          ++outliers;
          outliers_rejected += st == tn::UpdateStatus::kRejectedGate ? 1 : 0;
        } else {
          ++nominal;
          nominal_accepted += st == tn::UpdateStatus::kAccepted ? 1 : 0;
        }
      });
    }
    EXPECT_EQ(
        ekf.health().sensors(tn::kUsblVehicle).rejected_gate(),
        static_cast<uint64_t>(outliers_rejected + (nominal - nominal_accepted)) - rejected_before);
    rejected_before = static_cast<uint64_t>(outliers_rejected + (nominal - nominal_accepted));
  }
  std::printf("USBL gate: %d/%d injected 10 m jumps rejected, %d/%d nominal fixes accepted\n",
              outliers_rejected, outliers, nominal_accepted, nominal);
  ASSERT_GT(outliers, 20);
  EXPECT_EQ(outliers_rejected, outliers);
  EXPECT_GE(nominal_accepted, 0.99 * nominal);
}

// A filter that took one wrong detection (0.5 m off across the view) is sure of it and
// turns every right one away; with vision_reseed_count it re-seeds the panel from the
// run of consistent rejections and tracks the truth again. Without it, it stays wrong.
TEST(NavEkfGate, AFilterSureOfAWrongPanelReseedsFromAConsistentRunOfRejections) {
  double error_without = 0, error_with = 0;
  for (const uint32_t count : {0u, 20u}) {
    NavConfig c = base_config();
    c.set_init_mode(NavConfig::INIT_TANK);
    c.set_vision_reseed_count(count);
    tn::Ekf ekf(c);
    TruthParams p;
    p.p0 = tn::Vec3(0, 0, 0);
    p.l0 = tn::Vec3(3.5, 0.3, 0.1);
    TruthGen gen(p, 5);
    bool corrupted = false;
    tn::Vec3 truth_rel = tn::Vec3::Zero();
    for (double t = 0; t < 30; t += p.dt_s) {
      Tick tick = gen.step();
      if (!corrupted && !ekf.initialised() && !tick.in.vision.empty()) {
        tick.in.vision.front().p_c_p_m.x() += 0.5;
        corrupted = true;
      }
      feed(ekf, tick);
      truth_rel = tick.truth.segment<3>(tn::kL) - tick.truth.segment<3>(tn::kP);
    }
    ASSERT_TRUE(corrupted);
    const tn::State x = ekf.state();
    const double err = (x.segment<3>(tn::kL) - x.segment<3>(tn::kP) - truth_rel).norm();
    const auto& v = ekf.counters(tn::kVisionPanel);
    std::printf(
        "reseed after %u: relative error %.3f m, vision accepted %llu rejected %llu "
        "reseeded %llu\n",
        count, err, static_cast<unsigned long long>(v.accepted()),
        static_cast<unsigned long long>(v.rejected_gate()),
        static_cast<unsigned long long>(v.reseeded()));
    if (count == 0) {
      error_without = err;
      EXPECT_EQ(v.reseeded(), 0u);
    } else {
      error_with = err;
      EXPECT_EQ(v.reseeded(), 1u);
      EXPECT_GT(v.accepted(), 50u);  // the right detections are used again
    }
  }
  EXPECT_GT(error_without, 0.3);
  EXPECT_LT(error_with, 0.05);
}

// The vehicle's reported covariance of its position in P is the filter's plus the camera
// calibration's consider part: at least the mounting offset's variance on every axis, and
// the range scale along the camera-panel line; nothing added with a perfect calibration.
TEST(NavEkf, PoseInPCovarianceAddsTheCameraCalibrationsResidual) {
  for (const bool calibrated : {true, false}) {
    NavConfig c = base_config();
    c.set_init_mode(NavConfig::INIT_TANK);
    if (!calibrated)
      c.clear_camera_calibration();
    tn::Ekf ekf(c);
    TruthParams p;
    p.p0 = tn::Vec3(0, 0, 0);
    p.l0 = tn::Vec3(3.5, 0.3, 0.1);
    TruthGen gen(p, 8);
    for (double t = 0; t < 10; t += p.dt_s)
      feed(ekf, gen.step());
    ASSERT_TRUE(ekf.initialised());
    const tn::Mat3 f = ekf.p_p_b_covariance(false), b = ekf.p_p_b_covariance(true);
    const auto pe = ekf.panel_estimate();
    ASSERT_EQ(pe.p_p_b_covariance_size(), 9);
    for (int i = 0; i < 9; ++i)
      EXPECT_DOUBLE_EQ(pe.p_p_b_covariance(i), b(i / 3, i % 3));
    if (!calibrated) {
      EXPECT_LT((b - f).norm(), 1e-15);
      continue;
    }
    const auto& cc = c.camera_calibration();
    ASSERT_GT(cc.mount_m(), 0.0);
    Eigen::SelfAdjointEigenSolver<tn::Mat3> es(b - f);
    EXPECT_GE(es.eigenvalues().minCoeff(), 0.999 * cc.mount_m() * cc.mount_m());
    // Along x_P (the vehicle faces the panel, its camera 0.7 m ahead of the origin): the
    // range scale's part too.
    const double range_m = pe.p_p_b_m().x() - 0.7;
    ASSERT_GT(range_m, 1.0);
    EXPECT_GT((b - f)(0, 0),
              cc.mount_m() * cc.mount_m() + 0.8 * std::pow(cc.range_scale() * range_m, 2));
    std::printf(
        "pose in P, 1-sigma x y z: filter %.4f %.4f %.4f m, with the calibration "
        "%.4f %.4f %.4f m\n",
        std::sqrt(f(0, 0)), std::sqrt(f(1, 1)), std::sqrt(f(2, 2)), std::sqrt(b(0, 0)),
        std::sqrt(b(1, 1)), std::sqrt(b(2, 2)));
  }
}

// A run of rejected detections that disagree with each other (each one a different wrong
// pose, as far-off mirror poses are) does not re-seed the panel.
TEST(NavEkfGate, InconsistentRejectionsDoNotReseed) {
  NavConfig c = base_config();
  c.set_init_mode(NavConfig::INIT_TANK);
  c.set_vision_reseed_count(20);
  tn::Ekf ekf(c);
  TruthParams p;
  p.p0 = tn::Vec3(0, 0, 0);
  p.l0 = tn::Vec3(3.5, 0.3, 0.1);
  TruthGen gen(p, 6);
  int k = 0;
  for (double t = 0; t < 30; t += p.dt_s) {
    Tick tick = gen.step();
    if (t > 10) {
      for (auto& v : tick.in.vision)  // +-0.6 m jumps across the view, alternating
        v.p_c_p_m.x() += (k++ % 2 == 0 ? 0.6 : -0.6);
    }
    feed(ekf, tick);
  }
  const auto& v = ekf.counters(tn::kVisionPanel);
  EXPECT_GT(v.rejected_gate(), 100u);  // five times the re-seed count
  EXPECT_EQ(v.reseeded(), 0u);
}

// Figures for the closing note: navigation error relative to the panel
// (sigma x, y, z in P and yaw) while holding the 1.5 m and 0.7 m docking
// waypoints, USBL only vs USBL + vision. Truth generator noise levels as in
// the rest of this file (USBL 1 m, 2-10 s late; vision covariance of the detector).
TEST(NavEkfFigures, RelativeErrorAtDockingWaypointsUsblOnlyVersusVision) {
  std::printf(
      "waypoint (probe tips)  mode           sigma_x_m  sigma_y_m  sigma_z_m  sigma_yaw_deg\n");
  for (double wp : {1.5, 0.7}) {
    double sig_usbl_xy = 0, sig_vis_xy = 0;
    for (bool vision : {false, true}) {
      tn::Vec3 se = tn::Vec3::Zero();
      double se_yaw = 0;
      long n = 0;
      for (int r = 0; r < 4; ++r) {
        TruthParams p;
        p.vision = vision;
        p.accel_noise = 0.005;  // station keeping: small residual motion
        p.hold_rad_s = 0.3;
        p.v0 = tn::Vec3::Zero();
        p.yaw_amp_rad = 0.05;
        // Waypoints are of the probe tips, 0.8 m ahead of the vehicle origin
        // (config/vehicle/docking.pbtxt, config/scenarios); x_P = -x_W here.
        p.p0 = p.l0 + tn::Vec3(-(wp + 0.8), 0.05, 0.0);
        TruthGen gen(p, 700 + r);
        NavConfig c = base_config();
        c.set_accel_noise(0.02);
        c.set_position_noise(0);  // the generator's sensors have no bias
        std::mt19937_64 prng(800 + r);
        std::normal_distribution<double> n01(0, 1);
        c.set_panel_yaw_prior_rad(triton::geometry::wrap_pi(p.panel_yaw_rad + 0.1 * n01(prng)));
        tn::Ekf ekf(c);
        for (double t = 0; t < 150; t += p.dt_s) {
          const Tick tick = gen.step();
          feed(ekf, tick);
          if (!ekf.initialised() || tick.t_s < 60)
            continue;
          const auto est = ekf.panel_estimate();
          const tn::Mat3 r_w_p = triton::geometry::rot_zyx(
              tick.truth(tn::kA), tick.truth(tn::kA + 1), tick.truth(tn::kA + 2));
          const tn::Vec3 p_p_b =
              r_w_p.transpose() * (tick.truth.segment<3>(tn::kP) - tick.truth.segment<3>(tn::kL));
          const tn::Vec3 e(est.p_p_b_m().x() - p_p_b.x(), est.p_p_b_m().y() - p_p_b.y(),
                           est.p_p_b_m().z() - p_p_b.z());
          se += e.cwiseProduct(e);
          const double yaw_true =
              triton::geometry::wrap_pi(gen.yaw(tick.t_s) - tick.truth(tn::kA + 2));
          const double ey = triton::geometry::wrap_pi(est.yaw_p_b_rad() - yaw_true);
          se_yaw += ey * ey;
          ++n;
        }
      }
      const tn::Vec3 s = (se / static_cast<double>(n)).cwiseSqrt();
      const double sy = std::sqrt(se_yaw / static_cast<double>(n)) * 180 / M_PI;
      std::printf("%6.1f m  %-13s  %9.3f  %9.3f  %9.3f  %13.2f\n", wp,
                  vision ? "usbl+vision" : "usbl only", s.x(), s.y(), s.z(), sy);
      (vision ? sig_vis_xy : sig_usbl_xy) = std::hypot(s.x(), s.y());
      if (vision) {
        EXPECT_LT(s.x(), 0.1) << wp;  // docking tolerance is 10 cm
        EXPECT_LT(s.y(), 0.1) << wp;
        EXPECT_LT(s.z(), 0.1) << wp;
        EXPECT_LT(sy, 2.0) << wp;
      }
    }
    EXPECT_LT(sig_vis_xy, 0.2 * sig_usbl_xy) << wp;
  }
}
