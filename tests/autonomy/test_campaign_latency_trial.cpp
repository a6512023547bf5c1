// The latency modes through the docking trial runner (tools/campaign): a fixed zero latency
// runs the trial exactly as lock-step does, a fixed 200 ms latency (beyond the 100 ms
// period) changes the trajectory and is counted as overruns, and every mode reports the
// compute time of the vehicle's updates. Short trials (20 s of the tank).
#include <gtest/gtest.h>

#include <future>
#include <string>

#include "campaign.hpp"
#include "triton_test_paths.hpp"

namespace triton::campaign {
namespace {

TrialResult short_trial(const std::string& latency) {
  TrialSpec s;
  s.scenario = "tank";
  s.seed = 11;
  s.max_time_s = 20;
  s.record = true;
  s.latency = parse_latency(latency);
  return run_trial(triton::test::source_dir(), s);
}

bool same_samples(const TrialResult& a, const TrialResult& b) {
  if (a.samples.size() != b.samples.size())
    return false;
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    if (a.samples[i].t_s != b.samples[i].t_s || a.samples[i].true_p != b.samples[i].true_p ||
        a.samples[i].est_p != b.samples[i].est_p)
      return false;
  return true;
}

TEST(CampaignLatency, TrialRunsLockStepAtZeroAndLaterAt200Ms) {
  auto none_f = std::async(std::launch::async, [] { return short_trial("none"); });
  const TrialResult zero = short_trial("0");
  const TrialResult none = none_f.get();
  auto late_f = std::async(std::launch::async, [] { return short_trial("200"); });
  const TrialResult measured = short_trial("measured");
  const TrialResult late = late_f.get();

  ASSERT_GT(none.samples.size(), 30u);
  EXPECT_TRUE(same_samples(none, zero));
  EXPECT_EQ(none.log, zero.log);
  EXPECT_EQ(none.phases, zero.phases);
  EXPECT_EQ(none.timing.updates, zero.timing.updates);
  EXPECT_EQ(none.timing.latency, "none");
  EXPECT_EQ(zero.timing.latency, "fixed 0 ms");
  EXPECT_EQ(none.timing.overruns, 0u);

  // 200 ms on the 100 ms loop: every update overruns, half as many updates, and the vehicle
  // moves differently.
  EXPECT_FALSE(same_samples(none, late));
  EXPECT_EQ(late.timing.latency, "fixed 200 ms");
  EXPECT_EQ(late.timing.overruns, late.timing.updates);
  EXPECT_NEAR(late.timing.latency_max_ms, 200.0, 1e-9);
  EXPECT_NEAR(static_cast<double>(late.timing.updates), none.timing.updates / 2.0, 2.0);

  // The compute time is measured in every mode; measured charges it.
  for (const TrialResult* r : {&none, &zero, &late, &measured}) {
    EXPECT_GT(r->timing.compute_max_ms, 0.0);
    EXPECT_LE(r->timing.compute_p50_ms, r->timing.compute_p99_ms);
    EXPECT_LE(r->timing.compute_p99_ms, r->timing.compute_max_ms);
  }
  EXPECT_EQ(measured.timing.latency, "measured");
  EXPECT_NEAR(measured.timing.latency_max_ms, measured.timing.compute_max_ms, 1e-9);
  EXPECT_EQ(none.timing.latency_max_ms, 0.0);
}

}  // namespace
}  // namespace triton::campaign
