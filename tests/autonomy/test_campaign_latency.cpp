// The campaign's latency modes (tools/campaign, docs/campaigns.md "Latency"): the option's
// values, the compute time percentiles, and the delayed exchange driven directly on the
// simulator: a command's effect starts latency_s after the update, a latency longer than the
// exchange period carries over to the next exchanges, and a zero latency is the lock-step.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "campaign.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::campaign {
namespace {

// The tank's simulator in the exact world; the front camera only when asked (frames cost).
std::unique_ptr<triton::sim::Simulator> tank_sim(bool front_camera) {
  auto scfg =
      load_trial_scenario(triton::test::source_dir(), "tank", triton::config::WORLD_NOMINAL);
  scfg.mutable_front_camera()->set_enabled(front_camera);
  scfg.mutable_stereo_camera()->set_enabled(false);
  return std::make_unique<triton::sim::Simulator>(
      scfg, triton::sim::load_assets(scfg, triton::test::source_dir()), 5);
}

// Every thruster at the same set-point.
autonomy::Outputs thrust(const triton::sim::Simulator& sim, double setpoint) {
  autonomy::Outputs o;
  for (std::size_t i = 0; i < sim.thrusters().size(); ++i)
    o.thrusters.add_setpoint(setpoint);
  return o;
}

// When the set-point reached thruster 0, s before now: its force follows a first-order lag
// from zero, f = F (1 - exp(-age / tau)); tau from a thruster that had the set-point for a
// known age_ref_s (force f_ref).
double command_age_s(double f, double f_ref, double age_ref_s, double F) {
  const double tau_s = -age_ref_s / std::log(1.0 - f_ref / F);
  return -tau_s * std::log(1.0 - f / F);
}

void expect_same_body(triton::sim::Simulator& a, triton::sim::Simulator& b) {
  EXPECT_EQ(a.body().p_w, b.body().p_w);
  EXPECT_EQ(a.body().v_b, b.body().v_b);
  EXPECT_EQ(a.body().w_b, b.body().w_b);
  EXPECT_EQ(a.body().q_w_b.coeffs(), b.body().q_w_b.coeffs());
  EXPECT_EQ(a.thrusters().force_n(), b.thrusters().force_n());
}

TEST(CampaignLatency, ParsesTheOptionAndNamesBadValues) {
  EXPECT_EQ(parse_latency("none").mode, LatencySpec::Mode::kNone);
  EXPECT_EQ(parse_latency("measured").mode, LatencySpec::Mode::kMeasured);
  const LatencySpec fixed = parse_latency("50");
  EXPECT_EQ(fixed.mode, LatencySpec::Mode::kFixed);
  EXPECT_DOUBLE_EQ(fixed.fixed_s, 0.05);
  EXPECT_DOUBLE_EQ(fixed.latency_s(1.0), 0.05);
  EXPECT_EQ(fixed.name(), "fixed 50 ms");
  const LatencySpec slow = parse_latency("measured", "3");
  EXPECT_DOUBLE_EQ(slow.latency_s(0.01), 0.03);
  EXPECT_EQ(slow.name(), "measured x3");
  EXPECT_EQ(parse_latency("none").latency_s(0.5), 0.0);
  EXPECT_DOUBLE_EQ(parse_latency("0").latency_s(0.5), 0.0);
  auto message = [](const std::string& v, const std::string& scale) {
    try {
      parse_latency(v, scale);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  for (const std::string bad : {"fast", "-5", "50ms", "nan", "inf", ""}) {
    const std::string m = message(bad, "1");
    EXPECT_NE(m.find("--latency: '" + bad + "'"), std::string::npos) << m;
  }
  EXPECT_NE(message("measured", "0").find("--latency-scale: '0'"), std::string::npos);
  EXPECT_NE(message("measured", "x").find("--latency-scale: 'x'"), std::string::npos);
  EXPECT_NE(message("50", "3").find("--latency-scale 3"), std::string::npos);
}

TEST(CampaignLatency, ComputePercentilesAreNearestRank) {
  std::vector<double> ms;
  for (int i = 100; i >= 1; --i)
    ms.push_back(i);
  TimingStats s;
  compute_percentiles(ms, &s);
  EXPECT_EQ(s.updates, 100u);
  EXPECT_EQ(s.compute_p50_ms, 50.0);
  EXPECT_EQ(s.compute_p99_ms, 99.0);
  EXPECT_EQ(s.compute_max_ms, 100.0);
  compute_percentiles({7.0}, &s);
  EXPECT_EQ(s.compute_p50_ms, 7.0);
  EXPECT_EQ(s.compute_p99_ms, 7.0);
  compute_percentiles({}, &s);
  EXPECT_EQ(s.updates, 0u);
  EXPECT_EQ(s.compute_max_ms, 0.0);
}

TEST(CampaignLatency, FixedLatencyDelaysTheFirstThrusterCommand) {
  auto lock_sim = tank_sim(false);
  triton::sim::Simulator& lock = *lock_sim;
  auto late_sim = tank_sim(false);
  triton::sim::Simulator& late = *late_sim;
  const double F = lock.thrusters().steady_force_n(0, 0.6);
  ASSERT_GT(std::abs(F), 1.0);
  // Lock-step: the command acts over the whole exchange.
  (void)step_sim(lock, thrust(lock, 0.6), 0.1);
  const double f_lock = lock.thrusters().force_n()[0];
  // 50 ms of latency: the first 50 ms still run on zero thrust.
  const DelayedExchange ex = step_sim_delayed(late, thrust(late, 0.6), 0.1, 0.05);
  EXPECT_EQ(ex.periods, 1);
  EXPECT_NEAR(late.time_s(), 0.1, 1e-12);
  const double f_late = late.thrusters().force_n()[0];
  EXPECT_GT(std::abs(f_late), 0.0);
  EXPECT_LT(std::abs(f_late), std::abs(f_lock));
  EXPECT_NEAR(command_age_s(f_late, f_lock, 0.1, F), 0.05, 1e-6);
  // At exactly 50 ms it has not acted yet.
  auto edge_sim = tank_sim(false);
  triton::sim::Simulator& edge = *edge_sim;
  (void)step_sim_delayed(edge, thrust(edge, 0.6), 0.05, 0.05);
  EXPECT_EQ(edge.thrusters().force_n()[0], 0.0);
  auto idle_sim = tank_sim(false);
  triton::sim::Simulator& idle = *idle_sim;
  (void)idle.step(0.05);
  expect_same_body(edge, idle);
  (void)edge.step(0.005);
  EXPECT_GT(std::abs(edge.thrusters().force_n()[0]), 0.0);
}

TEST(CampaignLatency, ZeroLatencyIsTheLockStepExchange) {
  auto a_sim = tank_sim(true);
  triton::sim::Simulator& a = *a_sim;
  auto b_sim = tank_sim(true);
  triton::sim::Simulator& b = *b_sim;
  for (int k = 0; k < 5; ++k) {
    const double sp = 0.2 * k - 0.3;
    const autonomy::Inputs ia = step_sim(a, thrust(a, sp), 0.1);
    const DelayedExchange eb = step_sim_delayed(b, thrust(b, sp), 0.1, 0.0);
    EXPECT_EQ(eb.periods, 1);
    EXPECT_EQ(eb.frames_skipped, 0);
    EXPECT_EQ(a.time_s(), b.time_s());
    expect_same_body(a, b);
    ASSERT_EQ(ia.ahrs.size(), eb.inputs.ahrs.size());
    ASSERT_EQ(ia.dvl.size(), eb.inputs.dvl.size());
    ASSERT_EQ(ia.images.size(), eb.inputs.images.size());
    for (std::size_t i = 0; i < ia.dvl.size(); ++i)
      EXPECT_EQ(ia.dvl[i].SerializeAsString(), eb.inputs.dvl[i].SerializeAsString());
    for (std::size_t i = 0; i < ia.images.size(); ++i)
      EXPECT_EQ(ia.images[i].header().stamp_s(), eb.inputs.images[i].header().stamp_s());
  }
}

TEST(CampaignLatency, LatencyLongerThanThePeriodCarriesOver) {
  // 250 ms on a 100 ms loop: the vehicle misses two ticks, the command acts from 250 ms on,
  // and the next update, at 300 ms, reads every queued sensor message and the newest frame.
  auto late_sim = tank_sim(true);
  triton::sim::Simulator& late = *late_sim;
  const DelayedExchange ex = step_sim_delayed(late, thrust(late, 0.6), 0.1, 0.25);
  EXPECT_EQ(ex.periods, 3);
  EXPECT_NEAR(late.time_s(), 0.3, 1e-12);

  auto lock_sim = tank_sim(true);
  triton::sim::Simulator& lock = *lock_sim;
  autonomy::Inputs all = step_sim(lock, thrust(lock, 0.6), 0.1);
  const double f_lock = lock.thrusters().force_n()[0];
  for (int k = 0; k < 2; ++k) {
    const autonomy::Inputs more = step_sim(lock, thrust(lock, 0.6), 0.1);
    all.ahrs.insert(all.ahrs.end(), more.ahrs.begin(), more.ahrs.end());
    all.dvl.insert(all.dvl.end(), more.dvl.begin(), more.dvl.end());
    all.images.insert(all.images.end(), more.images.begin(), more.images.end());
  }
  const double F = lock.thrusters().steady_force_n(0, 0.6);
  EXPECT_NEAR(command_age_s(late.thrusters().force_n()[0], f_lock, 0.1, F), 0.05, 1e-6);
  // Queued: the AHRS and DVL messages of all three periods (the same count as lock-step).
  EXPECT_EQ(ex.inputs.ahrs.size(), all.ahrs.size());
  EXPECT_EQ(ex.inputs.dvl.size(), all.dvl.size());
  EXPECT_GT(ex.inputs.ahrs.size(), 2u);
  // The front camera's 10 Hz frames: only the newest is read, the others are skipped.
  ASSERT_GE(all.images.size(), 2u);
  ASSERT_EQ(ex.inputs.images.size(), 1u);
  EXPECT_EQ(ex.frames_skipped, static_cast<int>(all.images.size()) - 1);
  EXPECT_NEAR(ex.inputs.images[0].header().stamp_s(), all.images.back().header().stamp_s(), 0.006);
  // A latency of exactly two periods lands on the second tick.
  auto two_sim = tank_sim(false);
  triton::sim::Simulator& two = *two_sim;
  const DelayedExchange e2 = step_sim_delayed(two, thrust(two, 0.6), 0.1, 0.2);
  EXPECT_EQ(e2.periods, 2);
  EXPECT_EQ(two.thrusters().force_n()[0], 0.0);
}

TEST(CampaignLatency, RejectsAMeaninglessExchange) {
  auto sim_sim = tank_sim(false);
  triton::sim::Simulator& sim = *sim_sim;
  EXPECT_THROW(step_sim_delayed(sim, thrust(sim, 0), 0.0, 0.01), std::invalid_argument);
  EXPECT_THROW(step_sim_delayed(sim, thrust(sim, 0), 0.1, -0.01), std::invalid_argument);
  EXPECT_THROW(step_sim_delayed(sim, thrust(sim, 0), 0.1, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace triton::campaign
