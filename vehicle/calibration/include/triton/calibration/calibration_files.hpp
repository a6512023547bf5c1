// Node-side helpers (file I/O, not used by the components): the calibration files the vehicle
// reads (config/vehicle/front_camera.yaml, stereo_camera.yaml), written with their residuals,
// uncertainty and date, and read back for the start-up check.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/calibration/hand_eye.hpp"
#include "triton/calibration/mounting.hpp"
#include "triton/config/calibration.pb.h"

namespace triton::calibration {

// Where a calibration came from, for the file's header.
struct Provenance {
  std::string date;    // ISO date of the calibration, "2026-12-24"
  std::string source;  // the images' folder or recording
  std::string tool;    // e.g. "triton-calibrate intrinsics"
};

// Write to `path` through a temporary file renamed over it, so a failed write leaves the old
// file whole. Throws std::runtime_error naming the file.
void write_camera_yaml(const std::string& path, const IntrinsicsResult& r, const Provenance& p);
void write_stereo_yaml(const std::string& path, const StereoResult& r, const Provenance& p);
// The front camera's mounting as config/vehicle/front_camera_mount.pbtxt (FrontCameraMount).
void write_mount_pbtxt(const std::string& path, const MountingResult& r, const Provenance& p);
// The identified dynamics as config/vehicle/dynamics.pbtxt (DynamicsCalibration, date and
// source from p).
void write_dynamics_pbtxt(const std::string& path, triton::config::DynamicsCalibration d,
                          const Provenance& p);

// A recording's hw.dvl, hw.ahrs and hw.thrusters messages (MCAP, protobuf; other topics are
// skipped). Throws std::runtime_error naming the file when it cannot be read or a message does
// not parse; a file cut short (a crash) is read up to its last whole chunk.
DynamicsRecording read_dynamics_recording(const std::string& path);

// The arm against the stereo camera as config/vehicle/hand_eye.pbtxt (HandEyeCalibration, date
// and source from p).
void write_hand_eye_pbtxt(const std::string& path, triton::config::HandEyeCalibration h,
                          const Provenance& p);

// A camera image as an OpenCV image (MONO8, BGR8, JPEG or PNG); empty when it does not decode.
cv::Mat image_of(const triton::hw::CameraImage& im);

// What read_hand_eye_recording found, counts.
struct HandEyeRecordingSummary {
  int joint_states = 0, currents = 0, stereo_pairs = 0, pairs_decoded = 0;
};
// Feeds a recording's hw.arm_joints, hw.arm_currents and stereo hw.camera messages to `cal` in
// the file's order (a stereo pair's images decoded only when the calibrator wants the pair).
// Throws std::runtime_error naming the file when it cannot be read, a message does not parse or
// a wanted image does not decode; a file cut short is read up to its last whole chunk.
HandEyeRecordingSummary read_hand_eye_recording(const std::string& path, HandEyeCalibrator* cal);

// What a calibration file says about itself (nothing when it was not written by a calibration,
// e.g. the drawing's values).
struct CalibrationStamp {
  std::string file;
  std::optional<std::string> date;  // ISO date
  std::optional<double> residual;   // the file's own residual, in residual_unit
  double max_residual = 0;          // the bound this file is held to (set by the caller; 0: none)
  std::string residual_name = "reprojection residual";
  std::string residual_unit = "px";
};
// Throws std::runtime_error naming the file when it cannot be read.
CalibrationStamp read_calibration_stamp(const std::string& path);

// The start-up check: one warning per calibration older than max_age_days on `today` (ISO
// date), with a residual over its bound, or with no date at all. Pure.
std::vector<std::string> calibration_warnings(const std::vector<CalibrationStamp>& stamps,
                                              const std::string& today, double max_age_days);

// The vehicle's start-up check of the calibration files under root/config/vehicle/ against
// root/config/vehicle/calibration.pbtxt. Throws (naming the file) when a file cannot be read.
std::vector<std::string> check_vehicle_calibrations(const std::string& root,
                                                    const std::string& today);

// Days from 1970-01-01 of an ISO date "YYYY-MM-DD"; nullopt when malformed.
std::optional<long> days_of(const std::string& iso_date);
// Today's date (UTC) as ISO.
std::string today_iso();

}  // namespace triton::calibration
