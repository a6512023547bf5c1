#include "heading_run.hpp"

#include <cmath>

#include "campaign.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/geometry.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::campaign {

HeadingRun fly_heading_run(const std::string& root, const triton::config::SimConfig& scfg,
                           std::uint64_t seed, const triton::config::ControlConfig& control,
                           const triton::autonomy::AutonomyConfig& vehicle,
                           double heading_max_range_m, const std::string& program_path) {
  using triton::config::load;
  const auto drawn = triton::sim::trial_world(scfg, triton::sim::load_assets(scfg, root), seed);
  // The trial's vehicle in the calibration tank, with its front camera (its true mount and, in
  // the assets, its true intrinsics).
  auto tank = calibration_tank(root, drawn.cfg);
  *tank.mutable_front_camera() = drawn.cfg.front_camera();
  tank.mutable_stereo_camera()->set_enabled(false);
  // Facing the panel, the camera kHeadingRunStandoffM from its face and level with its centre.
  const triton::sim::Pose T_w_p = triton::sim::to_pose(tank.panel().pose_w());
  const triton::sim::Pose T_b_c = triton::sim::to_pose(tank.front_camera().pose_b());
  const Eigen::Vector3d p_w =
      T_w_p * Eigen::Vector3d(kHeadingRunStandoffM + T_b_c.translation().x(), 0, 0) +
      Eigen::Vector3d(0, 0, -T_b_c.translation().z());
  auto* start = tank.mutable_initial_pose_w();
  start->set_x(p_w.x());
  start->set_y(p_w.y());
  start->set_z(p_w.z());
  start->set_roll(0);
  start->set_pitch(0);
  start->set_yaw(triton::geometry::rpy_zyx(T_w_p.linear())(2) + M_PI);
  triton::sim::Simulator sim(tank, drawn.assets, seed);
  const triton::perception::PanelDetector detector(vehicle.detector, vehicle.panel_template,
                                                   vehicle.front_camera);
  const auto program_cfg = load<triton::config::DynamicsRunConfig>(
      program_path.empty() ? root + "/config/calibration/heading_run.pbtxt" : program_path);
  triton::calibration::ManoeuvreProgram program(program_cfg, control);
  triton::calibration::ManoeuvreInputs in;
  HeadingRun run;
  const auto dev = sim.sensor_deviations();
  run.dvl_yaw_rad = dev.dvl_misalignment_yaw_rad();
  run.ahrs_offset_rad = dev.ahrs_yaw_bias_rad() + dev.ahrs_mount_yaw_rad();
  double mag_sum = 0, wander_sum = 0;
  const double dt = 0.1, limit = program.duration_s() + 60.0;
  while (sim.time_s() < limit) {
    const auto out = program.update(in, sim.time_s());
    if (out.done)
      break;
    sim.set_thrusters(out.thrusters);
    const auto so = sim.step(dt);
    in.dvl = so.dvl;
    in.ahrs = so.ahrs;
    in.depth = so.depth;
    run.dvl.insert(run.dvl.end(), so.dvl.begin(), so.dvl.end());
    run.ahrs.insert(run.ahrs.end(), so.ahrs.begin(), so.ahrs.end());
    run.depth.insert(run.depth.end(), so.depth.begin(), so.depth.end());
    for (const auto& img : so.images) {
      if (img.camera_id() != triton::common::CAMERA_FRONT ||
          img.encoding() != triton::hw::ENCODING_BGR8 ||
          img.data().size() < static_cast<std::size_t>(img.step_bytes()) * img.height_px())
        continue;
      ++run.frames;
      const cv::Mat m(static_cast<int>(img.height_px()), static_cast<int>(img.width_px()), CV_8UC3,
                      const_cast<char*>(img.data().data()), img.step_bytes());
      const auto d = detector.detect(m);
      run.detections.push_back(detector.report(d, img.header().stamp_s(), 0.0));
      if (d.found && d.has_pose && d.p_c_p_m.norm() <= heading_max_range_m) {
        mag_sum += sim.ahrs().magnetic_offset_rad();
        wander_sum += sim.ahrs().heading_gm_rad();
        ++run.near_detections;
      }
    }
    run.contacts.update(sim);
  }
  run.duration_s = sim.time_s();
  if (run.near_detections > 0) {
    run.magnetic_mean_rad = mag_sum / run.near_detections;
    run.wander_mean_rad = wander_sum / run.near_detections;
  }
  return run;
}

triton::calibration::HeadingRecording heading_recording_of(const HeadingRun& run) {
  triton::calibration::HeadingRecording rec;
  for (const auto& m : run.dvl)
    rec.add(m);
  for (const auto& m : run.ahrs)
    rec.add(m);
  for (const auto& m : run.detections)
    rec.add(m);
  return rec;
}

}  // namespace triton::campaign
