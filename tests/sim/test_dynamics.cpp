// Physics against closed forms: steady surge speed (paper eq. 8), the yaw
// response (eq. 11, a Riccati equation with a closed-form solution), heave
// under net buoyancy, passive roll stability, thruster lag, currents.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_util.hpp"
#include "triton/geometry.hpp"
#include "triton/sim/dynamics.hpp"

namespace ts = triton::sim;
using triton::sim::testing::scenario;

namespace {
// Positive root of b x^2 + a x - f = 0 (damping a, b > 0, force f > 0).
double steady(double a, double b, double f) {
  return (-a + std::sqrt(a * a + 4 * b * f)) / (2 * b);
}
}  // namespace

TEST(Dynamics, SteadySurgeSpeedMatchesEq8) {
  const auto cfg = scenario("tank");
  const auto& m = cfg.vehicle();
  for (double X : {10.0, 40.0}) {
    ts::VehicleBody body(m);
    ts::Vec6 tau = ts::Vec6::Zero();
    tau[0] = X;
    for (int i = 0; i < 200 * 60; ++i) {
      body.step(0.005, tau, ts::Vec3::Zero());
    }
    const double u = steady(-m.xu(), -m.xuu(), X);
    EXPECT_NEAR(body.state().v_b.x(), u, 1e-3 * u) << "X = " << X;
  }
}

TEST(Dynamics, SurgeThrustersGiveTheEq8SpeedInTheFullSimulator) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);  // neutral, to stay mid-water
  cfg.mutable_initial_pose_w()->set_x(-6);
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 3);
  const double s = 0.6;
  sim.set_thrusters(ts::testing::setpoints({s, s, 0, 0, 0}));
  sim.step(40.0);
  const double X = 2 * cfg.thruster(0).max_thrust_n() * s * s;
  const double u = steady(-cfg.vehicle().xu(), -cfg.vehicle().xuu(), X);
  EXPECT_NEAR(sim.body().v_b.x(), u, 0.01 * u);
  EXPECT_NEAR(sim.body().v_b.y(), 0, 1e-3);
}

TEST(Dynamics, HeadingResponseMatchesEq11ClosedForm) {
  const auto cfg = scenario("tank");
  const auto& m = cfg.vehicle();
  const double N = 8.0, a = -m.nr(), b = -m.nrr(), I = m.ir_kgm2();
  // I rdot = N - a r - b r^2 = -b (r - r1)(r - r2).
  const double r1 = steady(a, b, N), r2 = (-a - std::sqrt(a * a + 4 * b * N)) / (2 * b);
  const double k = b * (r1 - r2) / I;
  auto r_of = [&](double t) {
    const double e = std::exp(-k * t);
    return r1 * (1 - e) / (1 - (r1 / r2) * e);
  };
  ts::VehicleBody body(m);
  ts::Vec6 tau = ts::Vec6::Zero();
  tau[5] = N;
  double t = 0, psi_ref = 0;
  const double h = 0.005;
  for (int i = 0; i < 200 * 10; ++i) {
    body.step(h, tau, ts::Vec3::Zero());
    psi_ref += 0.5 * (r_of(t) + r_of(t + h)) * h;
    t += h;
    if (i == 199 || i == 999 || i == 1999) {
      EXPECT_NEAR(body.state().w_b.z(), r_of(t), 0.005 * r1) << "t = " << t;
    }
  }
  const double psi = triton::geometry::rpy_zyx(body.state().q_w_b.toRotationMatrix()).z();
  EXPECT_NEAR(psi, triton::geometry::wrap_pi(psi_ref), 0.01 * psi_ref);
}

TEST(Dynamics, PositiveBuoyancyMakesTheVehicleRise) {
  const auto cfg = scenario("tank");
  const auto& m = cfg.vehicle();
  ASSERT_LT(m.w_minus_b_n(), 0) << "paper: W - B = -37.3 N, positively buoyant";
  ts::VehicleBody body(m);
  body.state().p_w.z() = 3;
  for (int i = 0; i < 200 * 30; ++i) {
    body.step(0.005, ts::Vec6::Zero(), ts::Vec3::Zero());
  }
  const double w = -steady(-m.zw(), -m.zww(), -m.w_minus_b_n());
  EXPECT_NEAR(body.state().v_b.z(), w, 0.002 * std::abs(w));
  EXPECT_LT(body.state().p_w.z(), 3 - 5);  // rose (no surface clamp in the bare body)
}

TEST(Dynamics, RollAndPitchArePassivelyStable) {
  const auto cfg = scenario("tank");
  ts::VehicleBody body(cfg.vehicle());
  body.state().q_w_b = Eigen::Quaterniond(triton::geometry::rot_zyx(0.3, -0.2, 0.5));
  for (int i = 0; i < 200 * 40; ++i) {
    body.step(0.005, ts::Vec6::Zero(), ts::Vec3::Zero());
  }
  const ts::Vec3 e = triton::geometry::rpy_zyx(body.state().q_w_b.toRotationMatrix());
  EXPECT_LT(std::abs(e.x()), 0.01);
  EXPECT_LT(std::abs(e.y()), 0.01);
}

TEST(Dynamics, ThrusterFirstOrderLagAndSaturation) {
  const auto cfg = scenario("tank");
  ts::Thrusters thr(cfg.thruster());
  EXPECT_FALSE(thr.set({1.0, 1.0}));  // wrong size is rejected
  ASSERT_TRUE(thr.set({2.0, -0.5, 0, 0, 0}));
  EXPECT_DOUBLE_EQ(thr.setpoints()[0], 1.0);  // saturated
  const double tau = cfg.thruster(0).time_constant_s();
  const int n = static_cast<int>(std::lround(tau / 0.001));
  for (int i = 0; i < n; ++i) {
    thr.step(0.001);
  }
  const double fmax = cfg.thruster(0).max_thrust_n();
  EXPECT_NEAR(thr.force_n()[0], fmax * (1 - std::exp(-1.0)), 1e-3 * fmax);
  EXPECT_NEAR(thr.force_n()[1], -0.25 * fmax * (1 - std::exp(-1.0)), 1e-3 * fmax);
  // Differential surge makes a yaw moment with the documented arm (y = -+0.35 m).
  for (int i = 0; i < 5000; ++i) {
    thr.step(0.001);
  }
  const auto w = thr.wrench_b();
  EXPECT_NEAR(w[0], 0.75 * fmax, 1e-6 * fmax);
  EXPECT_NEAR(w[5], 0.35 * fmax + 0.35 * 0.25 * fmax, 1e-6 * fmax);
}

TEST(Dynamics, ConstantCurrentCarriesTheVehicle) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  ts::VehicleBody body(cfg.vehicle());
  const ts::Vec3 c(0.0, 0.2, 0.0);
  for (int i = 0; i < 200 * 120; ++i) {
    body.step(0.005, ts::Vec6::Zero(), c);
  }
  EXPECT_NEAR(body.state().v_b.y(), 0.2, 0.002);
  // Drift: well over 0.9 x the current times the time (it accelerates at first).
  EXPECT_GT(body.state().p_w.y(), 0.9 * 0.2 * 120);
  EXPECT_LT(body.state().p_w.y(), 0.2 * 120);
}

TEST(Dynamics, GustsAreGaussMarkovWithConfiguredSigmaAndTau) {
  triton::config::SimCurrent c;
  c.set_gust_sigma_mps(0.1);
  c.set_gust_tau_s(5);
  ts::WaterCurrents w(c, triton::config::SimJet(), ts::Pose::Identity(), 42);
  const double h = 0.05;
  std::vector<double> x;
  for (int i = 0; i < 200000; ++i) {
    w.step(h, i * h);
    x.push_back(w.at(ts::Vec3::Zero()).x());
  }
  double m = 0, v = 0, cov = 0;
  for (double e : x) {
    m += e;
  }
  m /= static_cast<double>(x.size());
  const std::size_t lag = static_cast<std::size_t>(5 / h);
  for (std::size_t i = 0; i < x.size(); ++i) {
    v += (x[i] - m) * (x[i] - m);
    if (i + lag < x.size()) {
      cov += (x[i] - m) * (x[i + lag] - m);
    }
  }
  v /= static_cast<double>(x.size());
  cov /= static_cast<double>(x.size() - lag);
  EXPECT_NEAR(std::sqrt(v), 0.1, 0.01);
  EXPECT_NEAR(cov / v, std::exp(-1.0), 0.08);  // correlation at one tau
}

TEST(Dynamics, JetBlowsAlongItsAxisAndDecaysWithDistance) {
  const auto cfg = scenario("tank_currents");
  const ts::Pose T_w_p = ts::to_pose(cfg.panel().pose_w());
  ts::WaterCurrents w(cfg.current(), cfg.jet(), T_w_p, 5);
  w.step(0.01, 0);
  const ts::Vec3 d = (T_w_p.linear() * ts::to_vec(cfg.jet().direction_p())).normalized();
  const ts::Vec3 o = T_w_p * ts::to_vec(cfg.jet().position_p_m());
  const ts::Vec3 near = w.at(o + 2 * d), far = w.at(o + 4 * d);
  EXPECT_GT(near.dot(d), 0.3);                       // tens of cm/s at 2 m for 30-70 % of 14 kgf
  EXPECT_NEAR(far.dot(d) / near.dot(d), 0.5, 0.05);  // u_c ~ 1/x
  EXPECT_LT(w.at(o + 4 * d + ts::Vec3(0, 0, 2)).norm(), 0.05);  // narrow jet
  EXPECT_GE(w.jet_level(), cfg.jet().min_level());
  EXPECT_LE(w.jet_level(), cfg.jet().max_level());
}
