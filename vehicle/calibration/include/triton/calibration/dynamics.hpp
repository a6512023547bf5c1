// The vehicle's dynamics from its own manoeuvres: a program of step and sine twist requests it
// flies on one axis at a time (the others held by the cascade at the start pose), and the least
// squares fit of the surge/sway/heave/yaw model of eqs. 8-11 and of each thruster's thrust to
// what its sensors recorded. No I/O.
//
// Identifiability: in m dv/dt = D(v) v + sum_i b_i F_i every term can be scaled by one factor
// without changing the motion, so the motion alone cannot tell a heavy vehicle with strong
// thrusters from a light one with weak thrusters. Each group of thrusters that drives the same
// axes therefore keeps the drawing's mean forward thrust; the fit gives each thruster's share
// of it, its reverse ratio, and the plant in that thrust scale. That is what the controller
// needs: its feed-forward and allocation then give the true force ratios.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "triton/config/calibration.pb.h"
#include "triton/config/control.pb.h"
#include "triton/control/cascade.hpp"
#include "triton/hw.pb.h"

namespace triton::calibration {

// The samples a dynamics fit needs, from the vehicle's hardware-interface messages.
struct DynamicsRecording {
  struct Velocity {
    double t_s = 0;
    Eigen::Vector3d v_b_mps = Eigen::Vector3d::Zero();  // DVL bottom track, u v w in B
  };
  struct Rate {
    double t_s = 0;
    double r_radps = 0;  // AHRS rate about z_B
  };
  struct Setpoints {
    double t_s = 0;
    std::vector<double> setpoint;  // unitless, the thrusters' order
  };
  std::vector<Velocity> dvl;
  std::vector<Rate> yaw_rate;
  std::vector<Setpoints> thrusters;

  // Velocities without bottom lock or not finite are left out.
  void add(const triton::hw::DvlVelocity& m);
  void add(const triton::hw::AhrsAttitude& m);
  void add(const triton::hw::ThrusterSetpoints& m);
  double duration_s() const;
};

// What the manoeuvre program reads each update.
struct ManoeuvreInputs {
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::Depth> depth;
};

struct ManoeuvreOutput {
  triton::hw::ThrusterSetpoints thrusters;  // header stamp = t
  std::string segment;                      // e.g. "settle", "surge steps", "done"
  bool started = false;                     // every sensor seen once; the program's clock runs
  bool done = false;
};

// Flies DynamicsRunConfig: settle at the start pose, then each manoeuvre and a settle after it.
// Position is dead-reckoned from the DVL and the AHRS heading from the first update that has all
// three sensors (the start pose); depth from the depth sensor.
class ManoeuvreProgram {
 public:
  // Throws std::invalid_argument naming the field: a level or sine above the controller's
  // max_twist on that axis, a manoeuvre with neither levels nor sine cycles.
  ManoeuvreProgram(const triton::config::DynamicsRunConfig& run,
                   const triton::config::ControlConfig& control);
  ManoeuvreOutput update(const ManoeuvreInputs& in, double t_s);
  // The program's length from its start, s.
  double duration_s() const { return duration_s_; }

 private:
  struct Segment {
    double start_s = 0, end_s = 0;
    int manoeuvre = -1;  // index into run_.manoeuvre(); -1 = settle
  };
  double twist_at(const triton::config::DynamicsManoeuvre& m, double since_s) const;

  triton::config::DynamicsRunConfig run_;
  triton::control::CascadeController cascade_;
  std::vector<Segment> segments_;
  double duration_s_ = 0;
  // Dead reckoning.
  bool have_dvl_ = false, have_ahrs_ = false, have_depth_ = false, started_ = false;
  double t0_s_ = 0, last_dvl_t_s_ = 0;
  Eigen::Vector3d v_b_ = Eigen::Vector3d::Zero();
  Eigen::Vector2d xy_w_ = Eigen::Vector2d::Zero();
  double yaw_rad_ = 0, r_radps_ = 0, pitch_rad_ = 0, q_radps_ = 0, depth_m_ = 0;
  Eigen::Vector4d start_ = Eigen::Vector4d::Zero();  // x y z yaw held
  // Mean wrench [X Y Z N] of the last settle's second half: the open-loop manoeuvres' bias.
  Eigen::Vector4d hold_sum_ = Eigen::Vector4d::Zero(), hold_wrench_ = Eigen::Vector4d::Zero();
  int hold_n_ = 0;
  // A closed-loop manoeuvre's path: the held pose plus the integral of its speed.
  long path_segment_ = -1;
  double path_offset_ = 0, path_t_s_ = 0;
};

// The fit.
class DynamicsIdentifier {
 public:
  // `control`: the drawing's thrusters (geometry, forward thrust, reverse ratio) and model.
  // Throws std::invalid_argument naming the field when the config is out of range.
  DynamicsIdentifier(const triton::config::DynamicsIdentificationConfig& config,
                     const triton::config::ControlConfig& control);
  // The identified model and thrusters with the fit's residuals (date and source left for the
  // caller). Throws CalibrationError naming what is missing: no velocities or set-points, set-
  // points of the wrong size, an axis without its manoeuvre, a fit that is not a damping.
  triton::config::DynamicsCalibration identify(const DynamicsRecording& rec) const;

 private:
  triton::config::DynamicsIdentificationConfig cfg_;
  triton::config::ControlConfig control_;
};

}  // namespace triton::calibration
