// triton::geometry: angle wrapping, the ZYX rotation and its Euler angles, skew.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "triton/geometry.hpp"

namespace tg = triton::geometry;

TEST(Geometry, WrapPiIsHalfOpenAndExactInside) {
  EXPECT_EQ(tg::wrap_pi(M_PI), M_PI);
  EXPECT_EQ(tg::wrap_pi(-M_PI), M_PI);  // (-pi, pi]: -pi maps to pi
  EXPECT_NEAR(tg::wrap_pi(3 * M_PI + 0.2), -M_PI + 0.2, 1e-12);
  EXPECT_NEAR(tg::wrap_pi(-7 * M_PI / 2), M_PI / 2, 1e-12);
  EXPECT_EQ(tg::wrap_pi(0.0), 0.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> inside(-M_PI, M_PI), wide(-1e4, 1e4);
  for (int i = 0; i < 10000; ++i) {
    const double a = inside(rng);
    if (a == -M_PI)
      continue;
    ASSERT_EQ(tg::wrap_pi(a), a) << "an angle in (-pi, pi] must come back unchanged";
    const double b = wide(rng);
    const double w = tg::wrap_pi(b);
    ASSERT_GT(w, -M_PI);
    ASSERT_LE(w, M_PI);
    ASSERT_NEAR(std::remainder(w - b, 2 * M_PI), 0.0, 1e-9) << b;
  }
}

TEST(Geometry, WrapPiPassesNonFiniteThrough) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(tg::wrap_pi(inf), inf);
  EXPECT_EQ(tg::wrap_pi(-inf), -inf);
  EXPECT_TRUE(std::isnan(tg::wrap_pi(std::nan(""))));
}

TEST(Geometry, RotZyxIsYawThenPitchThenRoll) {
  const double r = 0.3, p = -0.2, y = 2.5;
  Eigen::Matrix3d rx, ry, rz;
  rx << 1, 0, 0, 0, std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r);
  ry << std::cos(p), 0, std::sin(p), 0, 1, 0, -std::sin(p), 0, std::cos(p);
  rz << std::cos(y), -std::sin(y), 0, std::sin(y), std::cos(y), 0, 0, 0, 1;
  EXPECT_TRUE(tg::rot_zyx(r, p, y).isApprox(rz * ry * rx, 1e-14));
  // A body x axis yawed by 90 deg points along W's y.
  EXPECT_TRUE((tg::rot_zyx(0, 0, M_PI / 2) * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY(), 1e-14));
}

TEST(Geometry, RpyZyxInvertsRotZyx) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ang(-M_PI + 1e-6, M_PI), pitch(-1.5, 1.5);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d e(ang(rng), pitch(rng), ang(rng));
    const Eigen::Vector3d back = tg::rpy_zyx(tg::rot_zyx(e.x(), e.y(), e.z()));
    for (int k = 0; k < 3; ++k)
      ASSERT_NEAR(tg::wrap_pi(back(k) - e(k)), 0.0, 1e-9) << i << " axis " << k;
  }
  // Yaw is reported in (-pi, pi]: a heading of exactly pi stays pi.
  EXPECT_GT(tg::rpy_zyx(tg::rot_zyx(0, 0, M_PI)).z(), 0.0);
}

TEST(Geometry, SkewIsTheCrossProduct) {
  const Eigen::Vector3d v(0.4, -1.2, 2.0), w(-3.0, 0.5, 0.25);
  EXPECT_TRUE((tg::skew(v) * w).isApprox(v.cross(w), 1e-15));
  EXPECT_TRUE((tg::skew(v) + tg::skew(v).transpose()).isZero(0.0));
}
