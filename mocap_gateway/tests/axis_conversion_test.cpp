// AxisConversion: Motive's Y-up stream to the world frame (z up) and rigid bodies to planes.

#include <gtest/gtest.h>

#include <numbers>

#include "axis_conversion.hpp"
#include "wingswarm/core/frames.hpp"

namespace wingswarm::mocap {
namespace {

TEST(AxisConversion, YUpStreamMapsToZUpWorldExactly) {
  const AxisConversion a(UpAxis::kY, 0.0, Eigen::Vector3d::Zero());
  // Motive Y up: a point 2 m above the floor, 1 m along x, 3 m along z (towards the viewer).
  EXPECT_EQ(a.position({1.0, 2.0, 3.0}), Eigen::Vector3d(1.0, -3.0, 2.0));
  EXPECT_EQ(a.R_WM().determinant(), 1.0);
}

TEST(AxisConversion, ZUpStreamIsIdentityUpToOriginAndHeading) {
  const AxisConversion a(UpAxis::kZ, std::numbers::pi / 2, Eigen::Vector3d(10, 0, 0));
  EXPECT_LT((a.position({1.0, 0.0, 2.0}) - Eigen::Vector3d(10.0, 1.0, 2.0)).norm(), 1e-12);
}

TEST(AxisConversion, ARigidBodyDefinedLevelNoseAlongXIsALevelPlane) {
  for (UpAxis up : {UpAxis::kY, UpAxis::kZ}) {
    const AxisConversion a(up, 0.0, Eigen::Vector3d::Zero());
    const Eigen::Matrix3d R_RB = a.body_in_rigid_body(Eigen::Vector3d::Zero());
    EXPECT_LT((a.attitude(Eigen::Quaterniond::Identity(), R_RB) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(AxisConversion, AYawAboutTheStreamsUpAxisIsAYawInTheWorld) {
  // Motive Y up: rotating the rigid body by +0.5 rad about Motive's y (up) is a 0.5 rad yaw
  // (nose to the left, counter-clockwise from above) in the world, with the nose leaving +x
  // towards +y_W = -z_M.
  const AxisConversion a(UpAxis::kY, 0.0, Eigen::Vector3d::Zero());
  const Eigen::Quaterniond q_MR(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  const Eigen::Matrix3d R_WB = a.attitude(q_MR, a.body_in_rigid_body(Eigen::Vector3d::Zero()));
  const Eigen::Vector3d euler = core::euler_from_rotation(R_WB);
  EXPECT_NEAR(euler.x(), 0.0, 1e-12);
  EXPECT_NEAR(euler.y(), 0.0, 1e-12);
  EXPECT_NEAR(euler.z(), 0.5, 1e-12);
}

TEST(AxisConversion, StreamHeadingIsKeptInThePlanesYaw) {
  const AxisConversion a(UpAxis::kY, 0.3, Eigen::Vector3d::Zero());
  const Eigen::Matrix3d R_WB =
      a.attitude(Eigen::Quaterniond::Identity(), a.body_in_rigid_body(Eigen::Vector3d::Zero()));
  EXPECT_NEAR(core::euler_from_rotation(R_WB).z(), 0.3, 1e-12);
}

TEST(AxisConversion, BodyOffsetRotatesTheBodyFrame) {
  const AxisConversion a(UpAxis::kY, 0.0, Eigen::Vector3d::Zero());
  const Eigen::Matrix3d R_WB =
      a.attitude(Eigen::Quaterniond::Identity(), a.body_in_rigid_body({0.0, 0.0, -1.0}));
  EXPECT_NEAR(core::euler_from_rotation(R_WB).z(), -1.0, 1e-12);
}

}  // namespace
}  // namespace wingswarm::mocap
