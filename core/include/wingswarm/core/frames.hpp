#pragma once
// Frames and angle conventions, stated once for the whole project.
//
// World frame W: x and y horizontal, z up; gravity is -g e_z in W.
// Body frame B: origin at the centre of mass, x forward (out of the nose), y left (out of the
// left wing), z up (out of the canopy): "FLU". Level flight with zero Euler angles has R_WB = I.
// Attitude: ZYX (yaw-pitch-roll) Euler angles (roll phi, pitch theta, yaw psi) with
//   R_WB = Rz(psi) * Ry(theta) * Rx(phi).
// With y to the left, a positive pitch rotates the nose DOWN and a positive roll lowers the right
// wing; positive yaw turns the nose to the left (counter-clockwise seen from above).
// Body rates w_WB are expressed in B. Linear velocity in the flight model's state is expressed
// in B (v_B); messages and logs carry it in W (v_W = R_WB v_B) and say so in their names.
// Airframe geometry tables that use x forward, y right, z down (FRD) convert as (x, -y, -z).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "wingswarm/core/vec3.hpp"

namespace wingswarm::core {

/// R_WB from ZYX Euler angles (roll, pitch, yaw).
template <class S>
Mat3<S> rotation_from_euler(const S& roll, const S& pitch, const S& yaw) {
  const S cr = cos(roll), sr = sin(roll);
  const S cp = cos(pitch), sp = sin(pitch);
  const S cy = cos(yaw), sy = sin(yaw);
  Mat3<S> r;
  r.m[0][0] = cy * cp;
  r.m[0][1] = cy * sp * sr - sy * cr;
  r.m[0][2] = cy * sp * cr + sy * sr;
  r.m[1][0] = sy * cp;
  r.m[1][1] = sy * sp * sr + cy * cr;
  r.m[1][2] = sy * sp * cr - cy * sr;
  r.m[2][0] = -sp;
  r.m[2][1] = cp * sr;
  r.m[2][2] = cp * cr;
  return r;
}

/// Euler-angle rates from body rates: d(roll, pitch, yaw)/dt = T_w^-1(roll, pitch) w_B.
/// Singular at pitch = +-pi/2 (the optimizer bounds pitch away from it).
template <class S>
Vec3<S> euler_rates(const S& roll, const S& pitch, const Vec3<S>& w_B) {
  const S cr = cos(roll), sr = sin(roll);
  const S tp = tan(pitch), cp = cos(pitch);
  const S q_sr_r_cr = w_B.y * sr + w_B.z * cr;
  return {w_B.x + q_sr_r_cr * tp, w_B.y * cr - w_B.z * sr, q_sr_r_cr / cp};
}

/// R_WB as an Eigen matrix.
Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& euler_zyx);

/// ZYX Euler angles (roll, pitch, yaw) of a rotation, yaw in (-pi, pi].
Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r_WB);

/// ZYX Euler angles of a unit quaternion q_WB.
Eigen::Vector3d euler_from_quaternion(const Eigen::Quaterniond& q_WB);

/// The angle equal to `angle` modulo 2 pi that is closest to `reference` (continuous yaw).
double unwrap_angle(double angle, double reference);

}  // namespace wingswarm::core
