#include "axis_conversion.hpp"

#include <cmath>

#include "wingswarm/core/frames.hpp"

namespace wingswarm::mocap {

AxisConversion::AxisConversion(UpAxis up, double world_yaw, const Eigen::Vector3d& p_WM)
    : p_WM_(p_WM) {
  Eigen::Matrix3d up_change = Eigen::Matrix3d::Identity();
  if (up == UpAxis::kY) {
    // A +90 deg rotation about x, written with exact 0/1 entries: (x, y, z)_M -> (x, -z, y)_W.
    up_change << 1, 0, 0,
                 0, 0, -1,
                 0, 1, 0;
  }
  Eigen::Matrix3d yaw = Eigen::Matrix3d::Identity();
  if (world_yaw != 0.0) yaw = Eigen::AngleAxisd(world_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  R_WM_ = yaw * up_change;
}

Eigen::Matrix3d AxisConversion::body_in_rigid_body(const Eigen::Vector3d& rpy_offset) const {
  // With R_MR = I the plane is level with its nose along the stream's x axis, whose heading in
  // W is h: then R_WB = Rz(h) = R_WM R_RB, so R_RB = R_WM^T Rz(h).
  Eigen::Matrix3d R_RB = R_WM_.transpose();
  const double heading = std::atan2(R_WM_(1, 0), R_WM_(0, 0));
  R_RB = R_RB * Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (!rpy_offset.isZero()) R_RB = R_RB * core::rotation_matrix(rpy_offset);
  return R_RB;
}

}  // namespace wingswarm::mocap
