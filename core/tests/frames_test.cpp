#include "wingswarm/core/frames.hpp"

#include <gtest/gtest.h>

#include <random>

namespace wingswarm::core {
namespace {

TEST(Frames, EulerAnglesRoundTripThroughRotationAndQuaternion) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d e(3.1 * u(rng), 1.5 * u(rng), 3.1 * u(rng));
    const Eigen::Matrix3d r = rotation_matrix(e);
    EXPECT_LT((euler_from_rotation(r) - e).norm(), 1e-9);
    EXPECT_LT((euler_from_quaternion(Eigen::Quaterniond(r)) - e).norm(), 1e-9);
    const Mat3<double> t = rotation_from_euler(e.x(), e.y(), e.z());
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(t.m[a][b], r(a, b), 1e-14);
  }
}

TEST(Frames, PositivePitchPutsTheNoseDownAndPositiveRollLowersTheRightWing) {
  const Eigen::Matrix3d pitch = rotation_matrix(Eigen::Vector3d(0, 0.3, 0));
  EXPECT_LT((pitch * Eigen::Vector3d::UnitX()).z(), 0.0);
  const Eigen::Matrix3d roll = rotation_matrix(Eigen::Vector3d(0.3, 0, 0));
  EXPECT_LT((roll * -Eigen::Vector3d::UnitY()).z(), 0.0);  // right wing is -y_B
}

TEST(Frames, EulerRatesInvertTheBodyRateMap) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d e(3.0 * u(rng), 1.4 * u(rng), 3.0 * u(rng));
    const Eigen::Vector3d w(u(rng), u(rng), u(rng));
    // Numerically: R(e + dt e_dot) ~ R(e) exp([w]x dt).
    const Vec3<double> ed = euler_rates(e.x(), e.y(), Vec3<double>(w));
    const double dt = 1e-6;
    const Eigen::Matrix3d r1 = rotation_matrix(e + dt * Eigen::Vector3d(ed.x, ed.y, ed.z));
    const Eigen::Matrix3d r2 =
        rotation_matrix(e) * Eigen::AngleAxisd(w.norm() * dt, w.normalized()).toRotationMatrix();
    EXPECT_LT((r1 - r2).norm(), 1e-10);
  }
}

TEST(Frames, UnwrapKeepsYawContinuous) {
  EXPECT_NEAR(unwrap_angle(-3.1, 3.1), 2 * M_PI - 3.1, 1e-12);
  EXPECT_NEAR(unwrap_angle(0.2, 12.7), 0.2 + 4 * M_PI, 1e-12);
  EXPECT_NEAR(unwrap_angle(1.0, 1.0), 1.0, 1e-15);
}

}  // namespace
}  // namespace wingswarm::core
