#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "triton/control/allocation.hpp"
#include "triton_test_plant.hpp"

namespace triton::control {
namespace {

ThrusterAllocator nominal() {
  return ThrusterAllocator(thrusters_from_config(test::load_vehicle_config()));
}

// Force each thruster gives for a set-point, through the thruster model.
Eigen::VectorXd forces_from(const ThrusterAllocator& a, const Eigen::VectorXd& s) {
  Eigen::VectorXd f(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    f(i) = ThrusterAllocator::force_from_setpoint(
        s(i), a.thrusters()[static_cast<std::size_t>(i)].max_thrust_n);
  }
  return f;
}

TEST(Allocation, NominalMatrixFromGeometry) {
  const auto a = nominal();
  ASSERT_EQ(a.size(), 5u);
  Eigen::MatrixXd expected(4, 5);
  // columns: surge port, surge starboard, heave bow, heave stern, sway; rows X Y Z N.
  // N = x * dir_y - y * dir_x: port (y = -0.35) gives +0.35 N m per N, starboard -0.35.
  expected << 1, 1, 0, 0, 0,  //
      0, 0, 0, 0, 1,          //
      0, 0, 1, 1, 0,          //
      0.35, -0.35, 0, 0, 0;
  EXPECT_TRUE(a.matrix().isApprox(expected, 1e-12)) << a.matrix();
}

TEST(Allocation, EachUnitWrenchIsReproducedBySetpoints) {
  const auto a = nominal();
  for (int axis = 0; axis < 4; ++axis) {
    for (double mag : {1.0, 10.0, -7.5}) {
      Eigen::Vector4d w = Eigen::Vector4d::Zero();
      w(axis) = mag;
      const Allocation out = a.allocate(w);
      ASSERT_FALSE(out.saturated) << "axis " << axis;
      // Through the thruster model the set-points give forces that make the wrench.
      const Eigen::VectorXd f = forces_from(a, out.setpoint);
      const Eigen::Vector4d produced = a.matrix() * f;
      EXPECT_TRUE(produced.isApprox(w, 1e-9) || (produced - w).norm() < 1e-9)
          << "axis " << axis << " produced " << produced.transpose();
      EXPECT_LT((out.wrench - w).norm(), 1e-9);
      // The uncontrolled roll and pitch moments stay zero (heave split evenly bow/stern).
      const Eigen::VectorXd full = a.full_matrix() * f;
      EXPECT_NEAR(full(3), 0.0, 1e-9);
      EXPECT_NEAR(full(4), 0.0, 1e-9);
      for (Eigen::Index i = 0; i < out.setpoint.size(); ++i) {
        EXPECT_LE(std::abs(out.setpoint(i)), 1.0);
      }
    }
  }
}

TEST(Allocation, ThrusterModelInverse) {
  for (double s : {-1.0, -0.5, -0.1, 0.0, 0.2, 0.7, 1.0}) {
    const double f = ThrusterAllocator::force_from_setpoint(s, 30.0);
    EXPECT_NEAR(ThrusterAllocator::setpoint_from_force(f, 30.0), s, 1e-12);
  }
  EXPECT_NEAR(ThrusterAllocator::force_from_setpoint(0.5, 30.0), 7.5, 1e-12);
  EXPECT_NEAR(ThrusterAllocator::force_from_setpoint(-1.0, 30.0), -30.0, 1e-12);
}

TEST(Allocation, SaturationKeepsDirection) {
  const auto a = nominal();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  int saturated = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector4d w(n(rng) * 100, n(rng) * 60, n(rng) * 100, n(rng) * 40);
    const Allocation out = a.allocate(w);
    const Eigen::VectorXd f = forces_from(a, out.setpoint);
    const Eigen::Vector4d produced = a.matrix() * f;
    for (Eigen::Index i = 0; i < f.size(); ++i)
      EXPECT_LE(std::abs(out.setpoint(i)), 1.0 + 1e-12);
    if (out.saturated) {
      ++saturated;
      EXPECT_LT(out.scale, 1.0);
      // Same direction: produced = scale * requested, and one thruster is at its limit.
      EXPECT_LT((produced - out.scale * w).norm(), 1e-6 * w.norm());
      EXPECT_NEAR(out.setpoint.cwiseAbs().maxCoeff(), 1.0, 1e-9);
      const double cos_angle = produced.dot(w) / (produced.norm() * w.norm());
      EXPECT_NEAR(cos_angle, 1.0, 1e-9);
    } else {
      EXPECT_LT((produced - w).norm(), 1e-6);
    }
  }
  EXPECT_GT(saturated, 50);  // the sample did exercise saturation
}

TEST(Allocation, RejectsBadGeometry) {
  auto ts = thrusters_from_config(test::load_vehicle_config());
  auto zero_dir = ts;
  zero_dir[2].dir_b = Eigen::Vector3d::Zero();
  try {
    ThrusterAllocator bad(zero_dir);
    FAIL() << "zero direction accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("heave_bow"), std::string::npos) << e.what();
  }
  auto no_sway = ts;
  no_sway.pop_back();  // nothing can push sideways: rank 3
  EXPECT_THROW(ThrusterAllocator bad(no_sway), std::invalid_argument);
  auto both_surge_centred = ts;
  both_surge_centred[0].p_b_m.y() = 0.0;
  both_surge_centred[1].p_b_m.y() = 0.0;  // no yaw moment left
  EXPECT_THROW(ThrusterAllocator bad(both_surge_centred), std::invalid_argument);
  auto weak = ts;
  weak[4].max_thrust_n = 0.0;
  EXPECT_THROW(ThrusterAllocator bad(weak), std::invalid_argument);
}

TEST(Allocation, PitchMomentComesFromTheHeavePairAloneAndLeavesXYZNAsRequested) {
  const auto a = nominal();
  ASSERT_TRUE(a.can_pitch());
  const Eigen::Vector4d w(12.0, -3.0, 37.0, 2.5);
  for (double m : {-6.0, 0.0, 4.0}) {
    const Allocation out = a.allocate(w, m);
    ASSERT_FALSE(out.saturated);
    const Eigen::VectorXd f = forces_from(a, out.setpoint);
    const Eigen::VectorXd full = a.full_matrix() * f;
    EXPECT_LT((a.matrix() * f - w).norm(), 1e-9) << "m " << m;
    EXPECT_NEAR(full(4), m, 1e-9);
    EXPECT_NEAR(out.pitch_moment_nm, m, 1e-9);
    EXPECT_NEAR(full(3), 0.0, 1e-9);  // no roll
    // Only the heave pair changes: bow - stern = M / 0.55 m.
    const Allocation level = a.allocate(w);
    EXPECT_NEAR(out.force_n(0), level.force_n(0), 1e-9);
    EXPECT_NEAR(out.force_n(4), level.force_n(4), 1e-9);
    EXPECT_NEAR(out.force_n(3) - out.force_n(2), m / 0.55, 1e-9);
  }
  // Without a differential pair (one heave thruster), no pitch is offered and none given.
  auto ts = thrusters_from_config(test::load_vehicle_config());
  ts.erase(ts.begin() + 3);
  ts[2].p_b_m.x() = 0.0;
  const ThrusterAllocator single(ts);
  EXPECT_FALSE(single.can_pitch());
  EXPECT_NEAR(single.allocate(w, 5.0).pitch_moment_nm, 0.0, 1e-9);
  EXPECT_TRUE(a.allocate(w, std::nan("")).setpoint.isZero());
}

TEST(Allocation, NonFiniteWrenchGivesZeroThrust) {
  const auto a = nominal();
  const Allocation out = a.allocate(Eigen::Vector4d(1.0, std::nan(""), 0.0, 0.0));
  EXPECT_TRUE(out.setpoint.isZero());
  EXPECT_TRUE(out.saturated);
}

}  // namespace
}  // namespace triton::control
