// Node-side helpers (file I/O) of the DVL/AHRS heading calibration: its recording read from
// MCAP and its file, config/vehicle/sensor_alignment.pbtxt.
#pragma once

#include <string>

#include "triton/calibration/calibration_files.hpp"
#include "triton/calibration/heading.hpp"
#include "triton/config/calibration.pb.h"

namespace triton::calibration {

// Where the vehicle reads its calibrated sensor alignment, under a config root.
inline constexpr const char* kSensorAlignmentFile = "/config/vehicle/sensor_alignment.pbtxt";

// A recording's hw.dvl, hw.ahrs and tlm.detection messages (MCAP, protobuf; other topics are
// skipped). Throws std::runtime_error naming the file when it cannot be read or a message does
// not parse; a file cut short is read up to its last whole chunk.
HeadingRecording read_heading_recording(const std::string& path);

// The alignment as config/vehicle/sensor_alignment.pbtxt (SensorAlignmentCalibration, date and
// source from p), through a temporary file renamed over it. Throws std::runtime_error naming
// the file.
void write_alignment_pbtxt(const std::string& path, triton::config::SensorAlignmentCalibration c,
                           const Provenance& p);

// The alignment file's stamp for the start-up check: its date and the worse of its two
// residuals against their bounds (as a ratio to the bound, 1 = at the bound).
CalibrationStamp alignment_stamp(const std::string& path,
                                 const triton::config::CalibrationCheckConfig& check);

}  // namespace triton::calibration
