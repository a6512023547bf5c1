// The simulated tank day's heading run: the vehicle flies config/calibration/heading_run.pbtxt
// (its ManoeuvreProgram) before the calibration tank's panel with the trial's as-built vehicle
// (its plant, thrusters, DVL, AHRS and front camera), its own panel detector running on the
// front camera's frames with the vehicle's beliefs; the messages a recording of the run holds,
// and the world's truth beside them for scoring. Tool/test code: it links the simulator.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "campaign.hpp"
#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/heading.hpp"
#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::campaign {

struct HeadingRun {
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::Depth> depth;
  std::vector<triton::telemetry::DetectionReport> detections;  // every front frame's
  HullContacts contacts;                                       // during the run
  std::uint32_t frames = 0;                                    // front camera frames
  double duration_s = 0;
  // Truth (scoring only): the DVL's drawn misalignment about z_B, rad; the AHRS's constant
  // heading offset (its drawn bias plus its mount's heading), rad; and at the detections within
  // heading_max_range_m of the camera, the mean of the magnetic deviation and of the slow
  // wander the AHRS heading carried, rad, and their count.
  double dvl_yaw_rad = 0;
  double ahrs_offset_rad = 0;
  double magnetic_mean_rad = 0, wander_mean_rad = 0;
  int near_detections = 0;
  // The offset as the run measures it: ahrs_offset_rad + magnetic_mean_rad + wander_mean_rad.
  double ahrs_lumped_rad() const { return ahrs_offset_rad + magnetic_mean_rad + wander_mean_rad; }
};

// Camera to the panel's face at the start, m (the run's legs: config/calibration/heading_run).
constexpr double kHeadingRunStandoffM = 1.1;

// `vehicle`: the vehicle's beliefs its detector runs with (front camera, panel detector and
// template). heading_max_range_m: the near detections' range for the truth's means, m.
// program_path: the DynamicsRunConfig flown (default root/config/calibration/heading_run.pbtxt).
HeadingRun fly_heading_run(const std::string& root, const triton::config::SimConfig& scfg,
                           std::uint64_t seed, const triton::config::ControlConfig& control,
                           const triton::autonomy::AutonomyConfig& vehicle,
                           double heading_max_range_m, const std::string& program_path = "");
// The run's messages as the estimate reads them.
triton::calibration::HeadingRecording heading_recording_of(const HeadingRun& run);

}  // namespace triton::campaign
