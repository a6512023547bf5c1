#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "triton/config.hpp"
#include "triton/docking/docking.hpp"
#include "triton/geometry.hpp"
#include "triton/telemetry.pb.h"
#include "triton_test_paths.hpp"
#include "triton_test_plant.hpp"

namespace triton::docking {
namespace {

using control::AxisMode;
using control::kX;
using control::kYaw;
using control::kZ;

triton::config::DockingConfig fast_config() {
  triton::config::DockingConfig c;
  c.set_min_vision_updates(5);
  c.set_panel_lost_s(3.0);
  c.set_waypoint_settle_s(1.0);
  c.set_docked_hold_s(1.0);
  c.set_reverse_s(2.0);
  c.set_max_retries(2);
  // The scripted tests place the vehicle origin: distances of the origin, seat at 0.45 m.
  c.set_reference_x_b_m(0.0);
  c.set_docked_x_p_m(0.45);
  return c;
}

// Panel at (10, 5, 3) with x_P pointing east (yaw pi/2): the vehicle docks facing west.
PanelEstimate panel() {
  PanelEstimate p;
  p.valid = true;
  p.p_w_p_m = Eigen::Vector3d(10, 5, 3);
  p.yaw_rad = M_PI / 2;
  return p;
}

// Inputs with the vehicle at distance d along x_P (facing the panel), speed u.
Inputs at(double d_m, double u_mps = 0.0) {
  Inputs in;
  in.panel = panel();
  in.vehicle.p_w_b_m = Eigen::Vector3d(10, 5 + d_m, 3);
  in.vehicle.yaw_rad = -M_PI / 2;
  in.vehicle.twist_b(0) = u_mps;
  return in;
}

// Run updates at 10 Hz from t for dur_s with fixed inputs; `tick` may edit them. With
// `seen` the panel detection is fresh at every update (the camera sees the panel).
Output run(DockingManoeuvre& m, Inputs in, double& t, double dur_s,
           const std::function<void(Inputs&)>& tick = {}, bool seen = true) {
  Output out;
  for (int k = 0; k < static_cast<int>(std::lround(dur_s / 0.1)); ++k) {
    if (seen)
      in.last_detection_s = t;
    if (tick)
      tick(in);
    out = m.update(in, t);
    t += 0.1;
  }
  return out;
}

TEST(DockingManoeuvre, ConfigChecksNameTheField) {
  auto c = fast_config();
  c.set_dock_near_m(2.0);
  try {
    DockingManoeuvre m(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("dock_near_m"), std::string::npos) << e.what();
  }
  c = fast_config();
  c.set_push_force_n(-1);
  EXPECT_THROW(DockingManoeuvre m(c), std::invalid_argument);
  c = fast_config();
  c.set_docked_x_p_m(0.9);
  EXPECT_THROW(DockingManoeuvre m(c), std::invalid_argument);
}

TEST(DockingManoeuvre, VehicleConfigLoads) {
  const std::string root = triton::test::source_dir();
  const auto cfg =
      triton::config::load<triton::config::DockingConfig>(root + "/config/vehicle/docking.pbtxt");
  DockingManoeuvre m(cfg);
  EXPECT_DOUBLE_EQ(m.config().dock_far_m(), 1.5);
  EXPECT_DOUBLE_EQ(m.config().dock_near_m(), 0.7);
}

TEST(DockingManoeuvre, WaypointDistancesAreOfTheProbeTips) {
  triton::config::DockingConfig c;  // reference_x_b_m 0.80, docked_x_p_m 0.80
  DockingManoeuvre m(c);
  EXPECT_NEAR(m.origin_x_p(0.7), 1.5, 1e-12);
  double t = 0.0;
  m.start(t);
  Inputs in = at(3.8);  // probe tips at the 3 m standoff
  Output o = m.update(in, t);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_NEAR(o.request.pose(1), 5 + 3.8, 1e-9);
  o = run(m, in, t, 2.5, [&](Inputs& i) { ++i.vision_updates; });
  EXPECT_EQ(o.step, Step::kDockFar);
  EXPECT_NEAR(o.request.pose(1), 5 + 2.3, 1e-9);  // tips at 1.5 m: origin at 2.3 m
  c.set_docked_x_p_m(1.6);                        // seat beyond the near waypoint
  EXPECT_THROW(DockingManoeuvre bad(c), std::invalid_argument);
}

TEST(DockingManoeuvre, PanelFromTelemetry) {
  triton::telemetry::PanelEstimate msg;
  EXPECT_FALSE(panel_from(msg).valid);
  msg.set_initialised(true);
  msg.mutable_p_w_p_m()->set_x(4.0);
  msg.mutable_p_w_p_m()->set_z(2.0);
  msg.set_yaw_rad(1.0);
  for (int i = 0; i < 36; ++i)
    msg.add_covariance(i);
  const PanelEstimate p = panel_from(msg);
  EXPECT_TRUE(p.valid);
  EXPECT_EQ(p.p_w_p_m, Eigen::Vector3d(4, 0, 2));
  EXPECT_EQ(p.yaw_rad, 1.0);
  EXPECT_EQ(p.cov_p_m2(1, 2), 8.0);  // row 1, column 2 of the 6x6
  EXPECT_EQ(p.cov_p_m2(2, 0), 12.0);
}

TEST(DockingManoeuvre, WaypointsAlongThePanelNormal) {
  DockingManoeuvre m(fast_config());
  const Eigen::Vector4d wp = m.waypoint_w(panel(), 1.5);
  EXPECT_NEAR(wp(0), 10.0, 1e-12);
  EXPECT_NEAR(wp(1), 6.5, 1e-12);
  EXPECT_NEAR(wp(2), 3.0, 1e-12);
  EXPECT_NEAR(wp(3), -M_PI / 2, 1e-12);  // facing -x_P = west
}

TEST(DockingManoeuvre, FullSequenceFromApproachToUndocked) {
  DockingManoeuvre m(fast_config());
  double t = 0.0;
  EXPECT_EQ(m.update(at(20.0), t).step, Step::kIdle);
  ASSERT_TRUE(m.start(t));
  EXPECT_FALSE(m.start(t));  // already active
  // Far away: approach with pose z, yaw and a forward twist.
  Output o = m.update(at(20.0), t);
  EXPECT_EQ(o.step, Step::kApproach);
  EXPECT_EQ(o.request.mode[kX], AxisMode::kTwist);
  EXPECT_EQ(o.request.mode[kZ], AxisMode::kPose);
  EXPECT_GT(o.request.twist(kX), 0.0);
  EXPECT_NEAR(o.request.pose(kYaw), -M_PI / 2, 1e-9);  // bearing to the waypoint (west)
  // Within USBL accuracy of the approach waypoint (3 m): centre.
  o = m.update(at(3.6), t += 0.1);
  EXPECT_EQ(o.step, Step::kCenter);
  ASSERT_EQ(o.events.size(), 1u);
  // Collect vision updates (one per update, detections fresh).
  Inputs in = at(3.0);
  o = run(m, in, t, 0.7, [&](Inputs& i) {
    ++i.vision_updates;
    i.last_detection_s = t;
  });
  EXPECT_EQ(o.step, Step::kDockFar);
  EXPECT_EQ(o.request.mode, (std::array<AxisMode, 4>{AxisMode::kPose, AxisMode::kPose,
                                                     AxisMode::kPose, AxisMode::kPose}));
  EXPECT_NEAR(o.request.pose(1), 6.5, 1e-9);
  // Out of tolerance: stays; within tolerance for the settle time: next waypoint.
  o = run(m, at(1.6), t, 2.0);
  EXPECT_EQ(o.step, Step::kDockFar);
  EXPECT_NEAR(o.waypoint_error_p(0), 0.1, 1e-9);
  o = run(m, at(1.52), t, 1.2);
  EXPECT_EQ(o.step, Step::kDockNear);
  EXPECT_NEAR(o.request.pose(1), 5.7, 1e-9);
  o = run(m, at(0.71), t, 1.2);
  EXPECT_EQ(o.step, Step::kPush);
  // Surge in slowly (twist u) with the force capped at push_force_n; sway held on the
  // docking line while far from the seat (push_hold_sway_m), free near it.
  EXPECT_EQ(o.request.mode[kX], AxisMode::kTwist);
  EXPECT_NEAR(o.request.twist(kX), fast_config().push_speed_mps(), 1e-9);
  EXPECT_NEAR(o.request.wrench_limit(kX), fast_config().push_force_n(), 1e-9);
  EXPECT_EQ(o.request.mode[control::kY], AxisMode::kPose);
  // Moving forward: not docked yet. Stopped at the seat: docked after the hold time.
  o = run(m, at(0.6, 0.1), t, 2.0);
  EXPECT_EQ(o.step, Step::kPush);
  o = run(m, at(0.5, 0.1), t, 0.1);
  EXPECT_EQ(o.step, Step::kPush);
  EXPECT_EQ(o.request.mode[control::kY], AxisMode::kWrench);  // near the seat: sway free
  EXPECT_NEAR(o.request.wrench(control::kY), 0.0, 1e-12);
  EXPECT_FALSE(o.request.hold_pitch_trim);  // not seated yet: the trim still levels it
  o = run(m, at(0.46, 0.0), t, 1.2);
  EXPECT_EQ(o.step, Step::kDocked);
  EXPECT_TRUE(o.docked);
  EXPECT_TRUE(o.request.hold_pitch_trim);           // the seat holds the pitch
  EXPECT_EQ(o.request.mode[kX], AxisMode::kTwist);  // keeps pushing
  EXPECT_NEAR(o.request.wrench_limit(kX), fast_config().push_force_n(), 1e-9);
  // Undock: reverse thrust, then back off to the far waypoint.
  ASSERT_TRUE(m.undock(t));
  o = m.update(at(0.46), t);
  EXPECT_EQ(o.step, Step::kUndockReverse);
  EXPECT_LT(o.request.wrench(kX), 0.0);
  o = run(m, at(0.8, -0.1), t, 2.3);
  EXPECT_EQ(o.step, Step::kUndockBackoff);
  EXPECT_NEAR(o.request.pose(1), 6.5, 1e-9);
  o = run(m, at(1.45), t, 0.2);
  EXPECT_EQ(o.step, Step::kUndocked);
  EXPECT_TRUE(o.finished);
  EXPECT_FALSE(o.failed);
  EXPECT_EQ(o.attempt, 1u);
  EXPECT_TRUE(m.start(t));  // redock is allowed after undocking
}

TEST(DockingManoeuvre, PanelLostWhileCentringBacksOffAndRetriesThenAborts) {
  auto cfg = fast_config();  // max_retries 2, panel_lost_s 3
  cfg.set_search_step_m(0);  // no search closer first (PanelNeverSeen... below)
  DockingManoeuvre m(cfg);
  double t = 0.0;
  m.start(t);
  Output o = m.update(at(3.0), t);
  EXPECT_EQ(o.step, Step::kCenter);
  // No detections: lost after 3 s, back off 1 m further out.
  o = run(m, at(3.0), t, 3.3, {}, false);
  EXPECT_EQ(o.step, Step::kBackoff);
  EXPECT_EQ(o.attempt, 2u);
  EXPECT_NEAR(o.request.pose(1), 5 + 4.0, 1e-6);
  o = run(m, at(4.0), t, 0.2);
  EXPECT_EQ(o.step, Step::kCenter);
  o = run(m, at(4.0), t, 3.3, {}, false);
  EXPECT_EQ(o.step, Step::kBackoff);
  EXPECT_EQ(o.attempt, 3u);
  o = run(m, at(5.0), t, 0.2);
  EXPECT_EQ(o.step, Step::kCenter);
  o = run(m, at(5.0), t, 3.3, {}, false);  // third loss: no retries left
  EXPECT_EQ(o.step, Step::kAbortBackoff);
  EXPECT_TRUE(o.failed);
  EXPECT_NE(o.failure.find("panel lost"), std::string::npos) << o.failure;
  // Backs off along x_P from where it is, then holds.
  EXPECT_NEAR(o.request.pose(1), 5 + 6.0, 1e-6);
  o = run(m, at(6.0), t, 0.2);
  EXPECT_EQ(o.step, Step::kAborted);
  EXPECT_TRUE(o.finished);
  EXPECT_NEAR(o.request.pose(1), 5 + 6.0, 1e-6);
}

// A panel never seen while centring is out of the camera's range, not lost: centre again
// search_step_m closer, down to search_min_standoff_m; then the back-off recovery as above.
// Retries are not used up by the search; a detection at the closer waypoint goes on to dock.
TEST(DockingManoeuvre, PanelNeverSeenWhileCentringSearchesCloserThenBacksOff) {
  auto cfg = fast_config();  // standoff 3.0 m, search 0.5 m down to 2.0 m, panel_lost_s 3
  {
    auto bad = cfg;
    bad.set_search_min_standoff_m(1.0);  // below dock_far_m 1.5
    EXPECT_THROW(
        {
          try {
            DockingManoeuvre bad_m(bad);
          } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("search_min_standoff_m"), std::string::npos);
            throw;
          }
        },
        std::invalid_argument);
  }
  DockingManoeuvre m(cfg);
  double t = 0.0;
  m.start(t);
  Output o = m.update(at(3.0), t);
  ASSERT_EQ(o.step, Step::kCenter);
  EXPECT_NEAR(o.request.pose(1), 5 + 3.0, 1e-6);
  o = run(m, at(3.0), t, 3.3, {}, false);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_EQ(o.attempt, 1u);
  EXPECT_NEAR(o.request.pose(1), 5 + 2.5, 1e-6);  // 0.5 m closer
  o = run(m, at(2.5), t, 3.3, {}, false);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_NEAR(o.request.pose(1), 5 + 2.0, 1e-6);  // the closest the search goes
  o = run(m, at(2.0), t, 3.3, {}, false);         // still nothing: back off as for a loss
  EXPECT_EQ(o.step, Step::kBackoff);
  EXPECT_EQ(o.attempt, 2u);
  EXPECT_NEAR(o.request.pose(1), 5 + 3.0, 1e-6);  // 1 m out from where it is
  // Back at the centring waypoint (still the searched 2.0 m) the panel is seen: dock.
  o = run(m, at(3.0), t, 0.2);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_NEAR(o.request.pose(1), 5 + 2.0, 1e-6);
  Inputs seen = at(2.0);
  o = run(m, seen, t, 1.0, [](Inputs& in) { ++in.vision_updates; });
  EXPECT_EQ(o.step, Step::kDockFar);
  EXPECT_FALSE(o.failed);
}

// With search_yaw_rad the centring that never sees the panel first looks that far to the
// left of the believed panel, then to the right (panel_lost_s each), and only then searches
// closer. Seen while looking aside, it turns back to the panel's estimate (the vision's by
// then) and docks.
TEST(DockingManoeuvre, PanelNeverSeenWhileCentringLooksToEitherSideFirst) {
  auto cfg = fast_config();  // standoff 3.0 m, search 0.5 m down to 2.0 m, panel_lost_s 3
  cfg.set_search_yaw_rad(0.5);
  DockingManoeuvre m(cfg);
  double t = 0.0;
  m.start(t);
  std::vector<std::string> events;
  // As run() (the panel unseen), keeping every update's events.
  auto unseen = [&](double d_m, double dur_s) {
    Output out;
    for (int k = 0; k < static_cast<int>(std::lround(dur_s / 0.1)); ++k) {
      out = m.update(at(d_m), t);
      events.insert(events.end(), out.events.begin(), out.events.end());
      t += 0.1;
    }
    return out;
  };
  Output o = m.update(at(3.0), t);
  ASSERT_EQ(o.step, Step::kCenter);
  const double at_panel = -M_PI / 2;  // the bearing from the vehicle to the panel
  EXPECT_NEAR(o.request.pose(3), at_panel, 1e-9);
  o = unseen(3.0, 3.3);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_NEAR(o.request.pose(3), at_panel + 0.5, 1e-9);  // to the left
  EXPECT_NEAR(o.request.pose(1), 5 + 3.0, 1e-6);         // from where it was
  ASSERT_FALSE(events.empty());
  EXPECT_NE(events.back().find("looking 0.5 rad beside it"), std::string::npos) << events.back();
  o = unseen(3.0, 3.3);
  EXPECT_NEAR(o.request.pose(3), at_panel - 0.5, 1e-9);  // to the right
  EXPECT_NEAR(o.request.pose(1), 5 + 3.0, 1e-6);
  EXPECT_NE(events.back().find("looking -0.5 rad beside it"), std::string::npos) << events.back();
  o = unseen(3.0, 3.3);
  EXPECT_EQ(o.step, Step::kCenter);
  EXPECT_EQ(o.attempt, 1u);
  EXPECT_NEAR(o.request.pose(3), at_panel, 1e-9);  // closer, at the panel again
  EXPECT_NEAR(o.request.pose(1), 5 + 2.5, 1e-6);
  EXPECT_NE(events.back().find("searching closer, at 2.5 m"), std::string::npos) << events.back();
  // Nothing at 2.5 m either: to the left again, and there the panel comes into view.
  o = unseen(2.5, 3.3);
  EXPECT_NEAR(o.request.pose(3), at_panel + 0.5, 1e-9);
  o = run(m, at(2.5), t, 0.1, [](Inputs& in) { ++in.vision_updates; });
  EXPECT_NEAR(o.request.pose(3), at_panel, 1e-9);  // seen: back to the panel's estimate
  o = run(m, at(2.5), t, 1.0, [](Inputs& in) { ++in.vision_updates; });
  EXPECT_EQ(o.step, Step::kDockFar);
  EXPECT_FALSE(o.failed);
}

TEST(DockingManoeuvre, AbortWhilePushingReversesFirst) {
  DockingManoeuvre m(fast_config());
  double t = 0.0;
  m.start(t);
  m.update(at(3.0), t);
  Inputs in = at(3.0);
  run(m, in, t, 0.7, [&](Inputs& i) {
    ++i.vision_updates;
    i.last_detection_s = t;
  });
  run(m, at(1.5), t, 1.2);
  Output o = run(m, at(0.7), t, 1.2);
  ASSERT_EQ(o.step, Step::kPush);
  m.abort(t, "operator");
  o = m.update(at(0.6), t);
  EXPECT_EQ(o.step, Step::kAbortReverse);
  EXPECT_LT(o.request.wrench(kX), 0.0);
  EXPECT_FALSE(o.failed);  // an operator abort is not a failure
  o = run(m, at(0.9, -0.1), t, 2.3);
  EXPECT_EQ(o.step, Step::kAbortBackoff);
  EXPECT_EQ(o.request.mode[kX], AxisMode::kPose);
  EXPECT_NEAR(o.request.pose(1), 5 + 0.9 + 1.0, 1e-6);  // 1 m further out than it was
  EXPECT_NEAR(o.request.pose(kYaw), -M_PI / 2, 1e-9);   // still facing the panel
}

TEST(DockingManoeuvre, AbortDuringApproachBacksOffWithoutReverse) {
  DockingManoeuvre m(fast_config());
  double t = 0.0;
  m.start(t);
  m.update(at(10.0), t);
  m.abort(t, "operator");
  const Output o = m.update(at(10.0), t + 0.1);
  EXPECT_EQ(o.step, Step::kAbortBackoff);
  EXPECT_NEAR(o.request.pose(1), 5 + 11.0, 1e-6);
}

TEST(DockingManoeuvre, SeatCheckIsOneSidedAndPurePushIsAvailable) {
  auto c = fast_config();  // seat at 0.45 m, tolerance 0.15 m
  c.set_push_speed_mps(0.0);
  DockingManoeuvre m(c);
  double t = 0.0;
  m.start(t);
  m.update(at(3.0), t);
  Inputs in = at(3.0);
  run(m, in, t, 0.7, [&](Inputs& i) { ++i.vision_updates; });
  run(m, at(1.5), t, 1.2);
  Output o = run(m, at(0.7), t, 1.2);
  ASSERT_EQ(o.step, Step::kPush);
  EXPECT_EQ(o.request.mode[kX], AxisMode::kWrench);  // push_speed_mps 0: force from the start
  EXPECT_NEAR(o.request.wrench(kX), c.push_force_n(), 1e-9);
  // The estimate 20 cm inside the seat (filter overshoot at the stop): still docked.
  o = run(m, at(0.25, 0.0), t, 1.2);
  EXPECT_EQ(o.step, Step::kDocked);
}

// Stopped at the seat depth but beside the funnels (0.5 m along the face, or 0.3 m high):
// not docked. On the docking line: docked.
TEST(DockingManoeuvre, SeatCheckNeedsTheDockingLine) {
  auto c = fast_config();  // seat at 0.45 m, offset tolerance 0.15 m
  DockingManoeuvre m(c);
  double t = 0.0;
  m.start(t);
  m.update(at(3.0), t);
  run(m, at(3.0), t, 0.7, [&](Inputs& i) { ++i.vision_updates; });
  run(m, at(1.5), t, 1.2);
  Output o = run(m, at(0.7), t, 1.2);
  ASSERT_EQ(o.step, Step::kPush);
  Inputs beside = at(0.45, 0.0);
  beside.vehicle.p_w_b_m.x() += 0.5;  // along the panel face
  o = run(m, beside, t, 3.0);
  EXPECT_EQ(o.step, Step::kPush);
  EXPECT_NEAR(std::abs(o.vehicle_p(1)), 0.5, 1e-6);
  Inputs high = at(0.45, 0.0);
  high.vehicle.p_w_b_m.z() -= 0.3;
  o = run(m, high, t, 3.0);
  EXPECT_EQ(o.step, Step::kPush);
  Inputs on_line = at(0.45, 0.0);
  on_line.vehicle.p_w_b_m.x() += 0.1;  // within the tolerance
  o = run(m, on_line, t, 1.2);
  EXPECT_EQ(o.step, Step::kDocked);
}

TEST(DockingManoeuvre, PushTimeoutRecovers) {
  auto c = fast_config();
  c.set_push_timeout_s(5.0);
  DockingManoeuvre m(c);
  double t = 0.0;
  m.start(t);
  m.update(at(3.0), t);
  Inputs in = at(3.0);
  run(m, in, t, 0.7, [&](Inputs& i) {
    ++i.vision_updates;
    i.last_detection_s = t;
  });
  run(m, at(1.5), t, 1.2);
  run(m, at(0.7), t, 1.2);
  // Stuck at 0.65 m (probe on the funnel rim): not seated, push times out.
  const Output o = run(m, at(0.65, 0.0), t, 5.5);
  EXPECT_EQ(o.step, Step::kBackoff);
  EXPECT_EQ(o.attempt, 2u);
}

TEST(DockingManoeuvre, NearWaypointTimeoutRecovers) {
  DockingManoeuvre m(fast_config());
  double t = 0.0;
  m.start(t);
  m.update(at(3.0), t);
  Inputs in = at(3.0);
  run(m, in, t, 0.7, [&](Inputs& i) {
    ++i.vision_updates;
    i.last_detection_s = t;
  });
  run(m, at(1.5), t, 1.2);
  Inputs off = at(0.7);
  off.vehicle.p_w_b_m.x() += 0.2;  // 20 cm off the axis, never within tolerance
  const Output o = run(m, off, t, fast_config().waypoint_timeout_s() + 0.5);
  EXPECT_EQ(o.step, Step::kBackoff);
}

// Closed loop: docking manoeuvre + cascade controller + the identified-model plant, with
// the panel face as a stiff wall where the vehicle's origin reaches docked_x_p_m, and a
// perception stand-in that reports a detection every 0.5 s while the panel is within a
// 60 deg horizontal field of view and 8 m. Optionally the estimates carry seeded noise
// (white + a slowly wandering bias) and the water a current. This tests the manoeuvre's
// logic with the controller, not the navigation filter: these are not docking results.
struct ClosedLoopResult {
  bool docked = false;
  double docked_at_s = -1.0;
  double pre_dock_error_true_m = 1e9;  // true distance to the 0.7 m waypoint when the push began
  Output last;
  double end_s = 0.0;
  std::string log;
};

struct Noise {
  double pos_sigma_m = 0.0;    // white noise on the vehicle position estimate, m
  double bias_sigma_m = 0.0;   // stationary sigma of a wandering position bias, m
  double yaw_sigma_rad = 0.0;  // white noise on yaw, rad
  double vel_sigma_mps = 0.0;  // white noise on u v w, m/s
  double panel_error_m = 0.0;  // fixed error of the panel position estimate (along y_P), m
};

ClosedLoopResult dock_closed_loop(const Noise& noise, const Eigen::Vector3d& current_force_w_n,
                                  std::uint64_t seed) {
  const auto ctl_cfg = control::test::load_vehicle_config();
  control::CascadeController ctl(ctl_cfg);
  control::test::Plant plant(ctl_cfg.model(), control::thrusters_from_config(ctl_cfg));
  plant.set_disturbance_w(current_force_w_n);
  triton::config::DockingConfig dcfg;  // defaults
  DockingManoeuvre m(dcfg);
  const PanelEstimate truth = panel();
  PanelEstimate est_panel = truth;
  est_panel.p_w_p_m.x() -= noise.panel_error_m;  // y_P = -x_W for x_P = +y_W
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  plant.set_state({16.0, 12.0, 2.0}, 0.0);  // 7+ m away, depth 1 m above, heading north
  m.start(0.0);
  Inputs in;
  in.panel = est_panel;
  ClosedLoopResult r;
  for (int k = 0; k < 6000 && !r.last.finished; ++k) {
    const double t = plant.t_s();
    const control::VehicleState s = plant.state();
    // Bias: first-order Gauss-Markov, 30 s correlation time.
    const double a = std::exp(-0.1 / 30.0);
    for (int i = 0; i < 3; ++i) {
      bias(i) = a * bias(i) + std::sqrt(1 - a * a) * noise.bias_sigma_m * n01(rng);
    }
    in.vehicle = s;
    for (int i = 0; i < 3; ++i) {
      in.vehicle.p_w_b_m(i) += bias(i) + noise.pos_sigma_m * n01(rng);
      in.vehicle.twist_b(i) += noise.vel_sigma_mps * n01(rng);
    }
    in.vehicle.yaw_rad = triton::geometry::wrap_pi(s.yaw_rad + noise.yaw_sigma_rad * n01(rng));
    const Eigen::Vector3d to_panel = truth.p_w_p_m - s.p_w_b_m;
    const double bearing = std::atan2(to_panel.y(), to_panel.x());
    if (k % 5 == 0 && std::abs(triton::geometry::wrap_pi(bearing - s.yaw_rad)) < M_PI / 6 &&
        to_panel.norm() < 8.0) {
      ++in.vision_updates;
      in.last_detection_s = t;
    }
    r.last = m.update(in, t);
    for (const auto& e : r.last.events)
      r.log += std::to_string(t) + " s: " + e + "\n";
    if (r.last.step == Step::kPush && r.pre_dock_error_true_m > 1e8) {
      r.pre_dock_error_true_m =
          (s.p_w_b_m - m.waypoint_w(truth, m.origin_x_p(dcfg.dock_near_m())).head<3>()).norm();
    }
    if (r.last.docked && !r.docked) {
      r.docked = true;
      r.docked_at_s = t;
      m.undock(t);
    }
    // Wall: the panel face stops the vehicle's origin at docked_x_p_m along x_P (x_P = +y_W).
    // The vehicle faces west (-y_W): body +x pushes toward the panel, the wall pushes back.
    const double pen = dcfg.docked_x_p_m() - (s.p_w_b_m.y() - truth.p_w_p_m.y());
    const double wall_n = pen > 0.0 ? std::min(0.0, -(20000.0 * pen) - 2000.0 * s.twist_b(0)) : 0.0;
    plant.set_contact_b(Eigen::Vector4d(wall_n, 0, 0, 0));
    const control::Output c = ctl.update(r.last.request, in.vehicle, t);
    plant.step(c.allocation.setpoint, 0.1);
  }
  r.end_s = plant.t_s();
  return r;
}

TEST(DockingManoeuvre, ClosedLoopDocksAndUndocksOnTheModel) {
  const ClosedLoopResult r = dock_closed_loop(Noise{}, Eigen::Vector3d::Zero(), 1);
  EXPECT_TRUE(r.docked) << r.log;
  EXPECT_EQ(r.last.step, Step::kUndocked) << r.last.failure << "\n" << r.log;
  EXPECT_FALSE(r.last.failed);
  EXPECT_EQ(r.last.attempt, 1u) << r.log;
  EXPECT_LT(r.pre_dock_error_true_m, 0.06);
  EXPECT_GT(r.docked_at_s, 30.0);  // it did travel
  EXPECT_LT(r.docked_at_s, 300.0) << r.log;
  std::cout << r.log << "pre-dock error " << r.pre_dock_error_true_m << " m, docked at "
            << r.docked_at_s << " s, undocked at " << r.end_s << " s\n";
}

TEST(DockingManoeuvre, ClosedLoopWithNoisyEstimatesAndACurrent) {
  // Estimate noise of the order of the EKF's at the panel (a few cm), a 3 cm panel error,
  // and a 10 N current from the north-west. Every seed must dock on the first attempt,
  // with the true pre-dock error inside the 10 cm funnel tolerance.
  Noise n;
  n.pos_sigma_m = 0.01;
  n.bias_sigma_m = 0.015;
  n.yaw_sigma_rad = 0.003;
  n.vel_sigma_mps = 0.005;
  n.panel_error_m = 0.03;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    const ClosedLoopResult r = dock_closed_loop(n, Eigen::Vector3d(7.0, 7.0, 0.0), seed);
    EXPECT_TRUE(r.docked) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.last.step, Step::kUndocked) << "seed " << seed << "\n" << r.log;
    EXPECT_LT(r.pre_dock_error_true_m, 0.10) << "seed " << seed;
    std::cout << "seed " << seed << ": pre-dock true error " << r.pre_dock_error_true_m
              << " m, docked at " << r.docked_at_s << " s, attempt " << r.last.attempt << "\n";
  }
}

}  // namespace
}  // namespace triton::docking
