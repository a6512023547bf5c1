// The dynamics fit on recordings of a known plant (simulated here, decoupled as eqs. 8-11, with
// a constant force on each axis and exact sensors), its errors on recordings that lack what it
// needs, the manoeuvre program's config checks, and the control config it writes into.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/config.hpp"
#include "triton/control/allocation.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;

namespace {

triton::config::ControlConfig drawing() {
  return triton::config::load<triton::config::ControlConfig>(triton::test::source_dir() +
                                                             "/config/vehicle/control.pbtxt");
}

struct Plant {
  double m[4] = {230, 400, 700, 70};       // mu mv mw Ir
  double d1[4] = {-50, -90, -50, -25};     // linear damping
  double d2[4] = {-110, -420, -300, -55};  // quadratic damping
  double wb = -30;                         // W - B, N
  // Constant surge and sway force (N) and yaw moment (N m) beside the thrusters: the net
  // weight's share through the trim's pitch and roll (heave's is wb).
  double offset[4] = {0.8, -0.6, 0.0, 0.3};
  double gain[5] = {0.9, 1.1, 1.0, 1.0, 1.05};     // true / drawn forward thrust
  double reverse[5] = {0.85, 0.9, 1.0, 1.0, 0.8};  // reverse ratios
};

// Set-points per excited axis: steps in both directions at three levels, held 6 s, then zero.
// Surge and yaw drive the surge pair (common and differential); heave biases the pair to hold
// the buoyancy.
std::vector<double> setpoints(int axis, double level) {
  std::vector<double> s(5, 0.0);
  s[2] = s[3] = 0.7;  // the heave pair holds ~30 N of buoyancy
  switch (axis) {
    case 0:
      s[0] = s[1] = level;
      break;
    case 1:
      s[4] = level;
      break;
    case 2:
      s[2] = s[3] = 0.7 + 0.3 * level;
      break;
    case 3:
      s[0] = level, s[1] = -level;
      break;
    default:
      break;
  }
  return s;
}

// Record a run of the plant: excited axes in turn (skip one with skip_axis).
tc::DynamicsRecording record(const Plant& p, int skip_axis = -1) {
  const auto ctl = drawing();
  const triton::control::ThrusterAllocator alloc(triton::control::thrusters_from_config(ctl));
  const Eigen::MatrixXd& B = alloc.matrix();
  tc::DynamicsRecording rec;
  double v[4] = {0, 0, 0, 0};
  std::vector<double> force(5, 0.0);
  const double h = 0.005;
  const double levels[] = {-0.3, 0.3, -0.6, 0.6, -0.9, 0.9, 0.0};
  double t = 0;
  int step = 0;
  for (int axis = 0; axis < 4; ++axis) {
    if (axis == skip_axis)
      continue;
    for (double level : levels) {
      const auto sp = setpoints(axis, level);
      for (int i = 0; i < 1200; ++i, ++step) {  // 6 s at 200 Hz
        if (step % 20 == 0) {
          tc::DynamicsRecording::Setpoints s;
          s.t_s = t;
          s.setpoint = sp;
          rec.thrusters.push_back(s);
        }
        if (step % 40 == 0)
          rec.dvl.push_back({t, Eigen::Vector3d(v[0], v[1], v[2])});
        if (step % 10 == 0)
          rec.yaw_rate.push_back({t, v[3]});
        // Thrusters: first-order lag 0.15 s toward F = gain max s|s| (reverse ratio below 0).
        for (int i2 = 0; i2 < 5; ++i2) {
          const double s = sp[static_cast<std::size_t>(i2)];
          const double target = p.gain[i2] *
                                alloc.thrusters()[static_cast<std::size_t>(i2)].max_thrust_n * s *
                                std::abs(s) * (s < 0 ? p.reverse[i2] : 1.0);
          force[static_cast<std::size_t>(i2)] +=
              (target - force[static_cast<std::size_t>(i2)]) * (1.0 - std::exp(-h / 0.15));
        }
        for (int a = 0; a < 4; ++a) {
          double tau = 0;
          for (int i2 = 0; i2 < 5; ++i2)
            tau += B(a, i2) * force[static_cast<std::size_t>(i2)];
          const double acc = (tau + p.d1[a] * v[a] + p.d2[a] * std::abs(v[a]) * v[a] +
                              (a == 2 ? p.wb : p.offset[a])) /
                             p.m[a];
          v[a] += acc * h;
        }
        t += h;
      }
    }
  }
  return rec;
}

triton::config::DynamicsIdentificationConfig fit_config() {
  return triton::config::load<triton::config::DynamicsIdentificationConfig>(
      triton::test::source_dir() + "/config/calibration/dynamics.pbtxt");
}

TEST(DynamicsFit, RecoversAKnownPlantFromExactSensors) {
  const Plant p;
  const auto d = tc::DynamicsIdentifier(fit_config(), drawing()).identify(record(p));
  // The thrust scale kept: each group's mean forward thrust is the drawing's (the surge pair:
  // (0.9 + 1.1) / 2 = 1; the heave pair: 1; sway alone: 1.05).
  const double g[4] = {1.0, 1.05, 1.0, 1.0};
  const auto& m = d.model();
  const double est_m[4] = {m.mu_kg(), m.mv_kg(), m.mw_kg(), m.ir_kgm2()};
  const double est_d1[4] = {m.xu(), m.yv(), m.zw(), m.nr()};
  const double est_d2[4] = {m.xuu(), m.yvv(), m.zww(), m.nrr()};
  for (int a = 0; a < 4; ++a) {
    SCOPED_TRACE(a);
    EXPECT_NEAR(est_m[a] / (p.m[a] / g[a]), 1.0, 0.01);
    EXPECT_NEAR(est_d1[a] / (p.d1[a] / g[a]), 1.0, 0.03);
    EXPECT_NEAR(est_d2[a] / (p.d2[a] / g[a]), 1.0, 0.03);
  }
  EXPECT_NEAR(m.w_minus_b_n() / p.wb, 1.0, 0.01);
  ASSERT_EQ(d.fit_size(), 4);
  for (int a : {0, 1, 3}) {
    SCOPED_TRACE(a);
    ASSERT_TRUE(d.fit(a).has_offset());
    EXPECT_NEAR(d.fit(a).offset(), p.offset[a] / g[a], 0.03);
  }
  EXPECT_FALSE(d.fit(2).has_offset());  // heave's is the model's w_minus_b_n
  ASSERT_EQ(d.thruster_size(), 5);
  EXPECT_NEAR(d.thruster(0).max_thrust_n() / 30.0, 0.9, 0.005);
  EXPECT_NEAR(d.thruster(1).max_thrust_n() / 30.0, 1.1, 0.005);
  EXPECT_NEAR(d.thruster(0).reverse_ratio(), 0.85, 0.01);
  EXPECT_NEAR(d.thruster(1).reverse_ratio(), 0.9, 0.01);
  EXPECT_NEAR(d.thruster(4).reverse_ratio(), 0.8, 0.01);
  EXPECT_TRUE(d.thruster(4).reverse_fitted());
  // The heave pair never reversed here: its ratio stays the drawing's and says so.
  EXPECT_FALSE(d.thruster(2).reverse_fitted());
  EXPECT_DOUBLE_EQ(d.thruster(2).reverse_ratio(), 1.0);
  for (const auto& f : d.fit())
    EXPECT_LT(f.fit_ratio(), 0.05) << f.axis();
}

TEST(DynamicsFit, NamesTheManoeuvreARecordingLacks) {
  const tc::DynamicsIdentifier id(fit_config(), drawing());
  try {
    id.identify(record(Plant{}, 1));
    FAIL() << "a recording without sway identified";
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("no sway manoeuvre"), std::string::npos) << e.what();
  }
  tc::DynamicsRecording empty;
  EXPECT_THROW(id.identify(empty), tc::CalibrationError);
  auto wrong = record(Plant{});
  wrong.thrusters[3].setpoint.pop_back();
  try {
    id.identify(wrong);
    FAIL();
  } catch (const tc::CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("4 values"), std::string::npos) << e.what();
  }
}

TEST(ManoeuvreProgram, RefusesLevelsAboveTheControllersLimit) {
  triton::config::DynamicsRunConfig run;
  auto* m = run.add_manoeuvre();
  m->set_axis(triton::config::DynamicsManoeuvre::SWAY);
  m->add_level(0.1);
  m->add_level(0.5);
  try {
    tc::ManoeuvreProgram p(run, drawing());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("manoeuvre[0].level[1]"), std::string::npos) << e.what();
  }
  m->clear_level();
  EXPECT_THROW(tc::ManoeuvreProgram(run, drawing()), std::invalid_argument);  // nothing to fly
}

TEST(ManoeuvreProgram, WaitsForItsSensorsThenFliesTheScheduleAndEnds) {
  const auto run = triton::config::load<triton::config::DynamicsRunConfig>(
      triton::test::source_dir() + "/config/calibration/dynamics_run.pbtxt");
  tc::ManoeuvreProgram p(run, drawing());
  tc::ManoeuvreInputs none;
  auto o = p.update(none, 0.0);
  EXPECT_FALSE(o.started);
  EXPECT_EQ(o.thrusters.setpoint_size(), 5);
  tc::ManoeuvreInputs in;
  in.dvl.emplace_back();
  in.dvl.back().set_bottom_lock(true);
  in.ahrs.emplace_back();
  in.depth.emplace_back();
  in.depth.back().set_depth_m(3.0);
  o = p.update(in, 1.0);
  EXPECT_TRUE(o.started);
  EXPECT_EQ(o.segment, "settle");
  o = p.update({}, 1.0 + run.settle_s() + 1.0);
  EXPECT_EQ(o.segment, "surge steps");
  o = p.update({}, 1.0 + p.duration_s() + 0.1);
  EXPECT_TRUE(o.done);
}

TEST(ApplyDynamics, ReplacesModelAndThrustAndRefusesOtherThrusters) {
  const Plant p;
  const auto d = tc::DynamicsIdentifier(fit_config(), drawing()).identify(record(p));
  auto ctl = drawing();
  triton::autonomy::apply_dynamics(d, &ctl);
  EXPECT_DOUBLE_EQ(ctl.model().mu_kg(), d.model().mu_kg());
  EXPECT_DOUBLE_EQ(ctl.thrusters(0).max_thrust_n(), d.thruster(0).max_thrust_n());
  EXPECT_DOUBLE_EQ(ctl.thrusters(4).reverse_ratio(), d.thruster(4).reverse_ratio());
  auto other = d;
  other.mutable_thruster(2)->set_name("vertical_bow");
  auto ctl2 = drawing();
  EXPECT_THROW(triton::autonomy::apply_dynamics(other, &ctl2), std::invalid_argument);
  EXPECT_DOUBLE_EQ(ctl2.model().mu_kg(), drawing().model().mu_kg());
  EXPECT_DOUBLE_EQ(ctl2.thrusters(0).max_thrust_n(), drawing().thrusters(0).max_thrust_n());
}

}  // namespace
