#include "wingswarm/core/frames.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::core {

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& euler_zyx) {
  return (Eigen::AngleAxisd(euler_zyx.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(euler_zyx.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(euler_zyx.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r) {
  // r(2,0) = -sin(pitch); clamp against rounding just outside [-1, 1].
  const double sp = std::clamp(-r(2, 0), -1.0, 1.0);
  const double pitch = std::asin(sp);
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return {roll, pitch, yaw};
}

Eigen::Vector3d euler_from_quaternion(const Eigen::Quaterniond& q_WB) {
  return euler_from_rotation(q_WB.normalized().toRotationMatrix());
}

double unwrap_angle(double angle, double reference) {
  constexpr double kTwoPi = 2.0 * M_PI;
  return angle - kTwoPi * std::round((angle - reference) / kTwoPi);
}

}  // namespace wingswarm::core
