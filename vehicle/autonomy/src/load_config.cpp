#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "triton/autonomy/autonomy.hpp"
#include "triton/config.hpp"

namespace triton::autonomy {

void apply_camera_mount(const triton::config::FrontCameraMount& m, triton::config::NavConfig* nav) {
  *nav->mutable_camera() = m.mount();
  nav->mutable_camera_calibration()->set_mount_m(m.position_sigma_m());
  nav->mutable_camera_calibration()->set_mount_rad(m.rotation_sigma_rad());
}

void apply_dynamics(const triton::config::DynamicsCalibration& d,
                    triton::config::ControlConfig* control) {
  if (d.thruster_size() != control->thrusters_size())
    throw std::invalid_argument("dynamics file lists " + std::to_string(d.thruster_size()) +
                                " thrusters, control.pbtxt " +
                                std::to_string(control->thrusters_size()));
  for (int i = 0; i < d.thruster_size(); ++i)
    if (d.thruster(i).name() != control->thrusters(i).name())
      throw std::invalid_argument("dynamics file thruster[" + std::to_string(i) + "] is '" +
                                  d.thruster(i).name() + "', control.pbtxt has '" +
                                  control->thrusters(i).name() + "'");
  for (int i = 0; i < d.thruster_size(); ++i) {
    auto* t = control->mutable_thrusters(i);
    t->set_max_thrust_n(d.thruster(i).max_thrust_n());
    t->set_reverse_ratio(d.thruster(i).reverse_ratio());
  }
  *control->mutable_model() = d.model();
}

void apply_sensor_alignment(const triton::config::SensorAlignmentCalibration& a,
                            triton::config::NavConfig* nav) {
  *nav->mutable_sensor_alignment() = a.alignment();
}

AutonomyConfig load_config(const std::string& root) {
  AutonomyConfig c;
  c.nav = triton::config::load<triton::config::NavConfig>(root + "/config/vehicle/nav/ekf.pbtxt");
  // A calibrated front camera mount replaces the drawing's, with the uncertainty it states.
  const std::string mount_file = root + "/config/vehicle/front_camera_mount.pbtxt";
  if (std::ifstream(mount_file).good()) {
    const auto m = triton::config::load<triton::config::FrontCameraMount>(mount_file);
    apply_camera_mount(m, &c.nav);
  }
  // A calibrated DVL yaw and AHRS heading offset (triton-calibrate heading).
  const std::string alignment_file = root + "/config/vehicle/sensor_alignment.pbtxt";
  if (std::ifstream(alignment_file).good())
    apply_sensor_alignment(
        triton::config::load<triton::config::SensorAlignmentCalibration>(alignment_file), &c.nav);
  c.detector = triton::config::load<triton::config::PanelDetectorConfig>(
      root + "/config/vehicle/perception/panel_detector.pbtxt");
  c.front_camera = triton::perception::load_camera_yaml(root + "/config/vehicle/front_camera.yaml");
  c.panel_template = cv::imread(root + "/config/vehicle/panel_template.png", cv::IMREAD_COLOR);
  if (c.panel_template.empty())
    throw std::runtime_error("cannot read " + root + "/config/vehicle/panel_template.png");
  c.control =
      triton::config::load<triton::config::ControlConfig>(root + "/config/vehicle/control.pbtxt");
  // Identified dynamics replace the drawing's model and thrust.
  const std::string dyn_file = root + "/config/vehicle/dynamics.pbtxt";
  if (std::ifstream(dyn_file).good()) {
    try {
      apply_dynamics(triton::config::load<triton::config::DynamicsCalibration>(dyn_file),
                     &c.control);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(dyn_file + ": " + e.what());
    }
  }
  c.docking =
      triton::config::load<triton::config::DockingConfig>(root + "/config/vehicle/docking.pbtxt");
  return c;
}

ManipulationConfig load_manipulation_config(const std::string& root) {
  ManipulationConfig m;
  m.arm = triton::config::load<triton::config::ArmConfig>(root + "/config/vehicle/arm/arm.pbtxt");
  m.valve = triton::config::load<triton::config::ValveDetectorConfig>(
      root + "/config/vehicle/perception/valve_detector.pbtxt");
  const std::string h = m.valve.histogram_file();
  m.valve_histogram = triton::perception::load_histogram(
      h.rfind('/', 0) == 0 ? h : root + "/config/vehicle/perception/" + h);
  m.marker = triton::config::load<triton::config::MarkerDetectorConfig>(
      root + "/config/vehicle/perception/marker_detector.pbtxt");
  m.handle = triton::config::load<triton::config::HandleDetectorConfig>(
      root + "/config/vehicle/perception/handle_detector.pbtxt");
  m.stereo = triton::perception::load_stereo_yaml(root + "/config/vehicle/stereo_camera.yaml");
  const std::string he_file = root + "/config/vehicle/hand_eye.pbtxt";
  if (std::ifstream(he_file).good())
    m.hand_eye = triton::config::load<triton::config::HandEyeCalibration>(he_file);
  return m;
}

}  // namespace triton::autonomy
