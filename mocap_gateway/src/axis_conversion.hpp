#pragma once
// From the motion-capture stream's axes M to the swarm's world frame W (x, y horizontal, z up;
// core/frames.hpp) and from a rigid body's frame R to the plane's body frame B (x forward,
// y left, z up). Motive streams Y up by default: M = (x, y up, z), so W = (x_M, -z_M, y_M).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace wingswarm::mocap {

/// Which stream axis points up.
enum class UpAxis { kY, kZ };

/// A fixed change of frames from the stream to the world and from rigid bodies to planes.
class AxisConversion {
 public:
  /// Identity (a Z-up stream whose origin and heading are the world's).
  AxisConversion() = default;

  /// @param up the stream's up axis.
  /// @param world_yaw heading of the stream's x axis in W, about W's z, after the up-axis change [rad].
  /// @param p_WM position of the stream's origin in W [m].
  AxisConversion(UpAxis up, double world_yaw, const Eigen::Vector3d& p_WM);

  /// R_WM: rotation of the stream's axes in W.
  const Eigen::Matrix3d& R_WM() const { return R_WM_; }

  /// Position in W of a point measured in the stream's axes [m].
  Eigen::Vector3d position(const Eigen::Vector3d& p_M) const { return R_WM_ * p_M + p_WM_; }
  /// A vector (no translation) measured in the stream's axes, in W.
  Eigen::Vector3d vector(const Eigen::Vector3d& v_M) const { return R_WM_ * v_M; }

  /// R_WB of a plane whose rigid body R has attitude q_MR in the stream, given R_RB (the plane's
  /// body frame in the rigid body's frame; see body_in_rigid_body()).
  Eigen::Matrix3d attitude(const Eigen::Quaterniond& q_MR, const Eigen::Matrix3d& R_RB) const {
    return R_WM_ * q_MR.normalized().toRotationMatrix() * R_RB;
  }

  /// R_RB for a rigid body defined (as Motive does) with its axes along the stream's axes while
  /// the plane sat level with its nose along the stream's x; `rpy_offset` (ZYX roll, pitch, yaw
  /// [rad]) is a further rotation of B for a body defined some other way.
  Eigen::Matrix3d body_in_rigid_body(const Eigen::Vector3d& rpy_offset) const;

 private:
  Eigen::Matrix3d R_WM_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_WM_ = Eigen::Vector3d::Zero();
};

}  // namespace wingswarm::mocap
