// Thruster allocation: a 4-DoF body wrench [X Y Z N] (N, N, N, N m in B) ->
// thruster forces (pseudo-inverse of the allocation matrix, saturation by
// uniform scaling so the wrench direction is kept) -> normalised set-points
// through the inverse of the thruster model F = F_max s |s|.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace triton::config {
class ControlConfig;
}

namespace triton::control {

// A thruster fixed to the body: position and positive-thrust direction in B.
struct Thruster {
  std::string name;
  Eigen::Vector3d p_b_m = Eigen::Vector3d::Zero();   // point of application in B, m
  Eigen::Vector3d dir_b = Eigen::Vector3d::UnitX();  // direction of positive thrust in B, unitless
  double max_thrust_n = 30.0;                        // thrust at set-point +1, N
  double reverse_ratio = 1.0;                        // thrust at -1 over thrust at +1, unitless
};

// Thrusters as configured (order kept).
std::vector<Thruster> thrusters_from_config(const triton::config::ControlConfig& cfg);

// Result of one allocation.
struct Allocation {
  Eigen::VectorXd force_n;     // per-thruster force after scaling, N
  Eigen::VectorXd setpoint;    // per-thruster normalised command in [-1, 1], unitless
  Eigen::Vector4d wrench;      // wrench the forces produce, [X Y Z N] in B (N, N m)
  double pitch_moment_nm = 0;  // pitch moment M the forces produce, N m about y_B
  double scale = 1.0;          // factor applied to the requested wrench, in (0, 1]
  bool saturated = false;      // scale < 1: a thruster would have exceeded its limit
};

class ThrusterAllocator {
 public:
  // Throws std::invalid_argument if a direction is zero, a limit is not positive, or the
  // thrusters cannot produce every wrench in X Y Z N (allocation matrix rank < 4).
  explicit ThrusterAllocator(std::vector<Thruster> thrusters);

  // Allocate a wrench [X Y Z N] in B (N, N m). Non-finite requests give zero thrust.
  Allocation allocate(const Eigen::Vector4d& wrench) const;
  // The same and a pitch moment M (N m about y_B): the least-norm forces that give
  // [X Y Z M N] exactly (before saturation scaling). Needs can_pitch(); otherwise the
  // pitch moment is ignored. A non-finite moment gives zero thrust.
  Allocation allocate(const Eigen::Vector4d& wrench, double pitch_moment_nm) const;
  // The thrusters can give a pitch moment with zero X Y Z N (Girona 500: the heave pair's
  // differential).
  bool can_pitch() const { return can_pitch_; }

  // 4 x n matrix mapping thruster forces (N) to [X Y Z N].
  const Eigen::MatrixXd& matrix() const { return b_; }
  // n x 4 pseudo-inverse of matrix().
  const Eigen::MatrixXd& pseudo_inverse() const { return b_pinv_; }
  // 6 x n matrix mapping forces to the full wrench [X Y Z K M N] (for checks of the
  // uncontrolled roll and pitch moments).
  const Eigen::MatrixXd& full_matrix() const { return b6_; }
  const std::vector<Thruster>& thrusters() const { return thrusters_; }
  std::size_t size() const { return thrusters_.size(); }

  // Thruster model and its inverse: F = F_max s |s| (times reverse_ratio for s < 0)
  //   <=>  s = sign(F) sqrt(|F| / F_max') with F_max' the limit in F's direction.
  static double force_from_setpoint(double setpoint, double max_thrust_n,
                                    double reverse_ratio = 1.0);
  static double setpoint_from_force(double force_n, double max_thrust_n,
                                    double reverse_ratio = 1.0);

 private:
  std::vector<Thruster> thrusters_;
  Eigen::MatrixXd b_;
  Eigen::MatrixXd b_pinv_;
  Eigen::MatrixXd b6_;
  Eigen::MatrixXd b5_pinv_;  // n x 5 pseudo-inverse of [X Y Z M N] (when can_pitch_)
  bool can_pitch_ = false;
  Eigen::VectorXd max_n_;      // forward limit per thruster, N
  Eigen::VectorXd reverse_n_;  // reverse limit per thruster, N
  Allocation finish(Eigen::VectorXd force_n) const;
};

}  // namespace triton::control
