// The full intervention through triton::autonomy::Autonomy on the lock-step simulator,
// scored with the simulator's ground truth.
#include "intervention_rig.hpp"

namespace triton::autonomy {
namespace {
using telemetry::Phase;
using testing::Rig;

TEST(Intervention, DockTurnValveUnplugRedockPlugParkUndock) {
  Rig r(1);
  r.command().mutable_start();
  // The handle (socket top) the vehicle plans with, against the truth in the camera it was
  // seen from: at DETECT and after the redock (fresh detections: the camera sees the panel
  // from elsewhere, so samples from before the undock would put the socket where it was).
  double detect_err_m = -1, plug_err_m = -1, camera_moved_m = -1;
  Eigen::Vector3d cam_p0 = Eigen::Vector3d::Zero();
  auto handle_check = [&] {
    const Manipulation* m = r.a.manipulation();
    if (m == nullptr || !m->T_c_h())
      return;
    const Eigen::Isometry3d T_p_c = r.sim.T_w_p().inverse() * r.sim.T_w_stereo_left();
    const double e =
        (m->T_c_h()->translation() - T_p_c.inverse() * r.sim.hotstab().socket_top_p()).norm();
    for (const auto& ev : r.last.events) {
      if (ev.find("manipulation: valve and connector detected") != std::string::npos) {
        detect_err_m = e;
        cam_p0 = T_p_c.translation();
      }
      if (ev.find("manipulation: socket from") != std::string::npos) {
        plug_err_m = e;
        camera_moved_m = (T_p_c.translation() - cam_p0).norm();
      }
    }
  };
  const bool done = r.run_until(
      [&] {
        handle_check();
        return r.phase() == telemetry::PHASE_DONE || r.phase() == telemetry::PHASE_ABORT;
      },
      900.0);
  std::cout << r.log;
  ASSERT_TRUE(done) << r.log;
  EXPECT_EQ(r.phase(), telemetry::PHASE_DONE);
  const auto g = r.sim.truth();
  EXPECT_NEAR(g.valve_angle_rad(), r.scfg.valve().range_rad(), 1e-3) << "valve turned";
  EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_PLUGGED);
  EXPECT_EQ(r.sim.hotstab().jams(), 0);
  EXPECT_FALSE(r.sim.docked());
  EXPECT_EQ(r.sim.collisions(), 0u);
  const Manipulation* m = r.a.manipulation();
  ASSERT_NE(m, nullptr);
  const ManipReport rep = m->report();
  EXPECT_TRUE(rep.valve_turned && rep.unplugged && rep.plugged && rep.parked);
  std::cout << "handle error at DETECT " << detect_err_m * 1e3 << " mm, after the redock "
            << plug_err_m * 1e3 << " mm (the camera moved " << camera_moved_m * 1e3
            << " mm relative to the panel)\n";
  EXPECT_GE(detect_err_m, 0);
  EXPECT_LT(detect_err_m, 0.003);
  EXPECT_GE(plug_err_m, 0);
  EXPECT_LT(plug_err_m, 0.003);
  // The touch-off's tool correction against the simulator's tool beyond the gripper marker
  // (0.7 of its tool-length error, along x_E): the rest is the other vertical errors it lumps
  // in (T_a_c, joints, the valve's pose), ~0.5 mm.
  const auto& tg = r.sim.arm().true_geometry();
  const double beyond_m = 0.7 * (tg.lt - r.sim.arm().nominal_geometry().lt);
  std::cout << "touch-off: tool " << rep.tool_correction_m * 1e3 << " mm, the simulator's "
            << beyond_m * 1e3 << " mm beyond the marker\n";
  EXPECT_TRUE(rep.touched);
  EXPECT_NEAR(rep.tool_correction_m, beyond_m, 0.0012);
  EXPECT_NEAR(m->servo().tool_correction_m(), rep.tool_correction_m, 1e-12);
  // The press on the stab handle's spring found the seat within the handle estimate's
  // error of it (the exact world: the estimate is off by the stereo fits alone), and the
  // centring on its lateral spring the stab's axis.
  std::cout << "press on the handle: the seat " << rep.connector_touch_height_m * 1e3
            << " mm above the estimate\n";
  EXPECT_TRUE(rep.connector_touched);
  EXPECT_LT(std::abs(rep.connector_touch_height_m), 0.003);
  EXPECT_TRUE(rep.connector_centred);
  std::cout << "finished at " << r.sim.time_s() << " s sim\n";
}

}  // namespace
}  // namespace triton::autonomy
