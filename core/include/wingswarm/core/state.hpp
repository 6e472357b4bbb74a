#pragma once
// The paper's 16-state model: x = [r, theta, delta, delta_t, v, omega], u = [u_cs, u_t].

#include <Eigen/Core>

namespace wingswarm::core {

inline constexpr int kNx = 16;  ///< state dimension
inline constexpr int kNu = 4;   ///< input dimension
inline constexpr int kNz = kNx + kNu;

using StateVector = Eigen::Matrix<double, kNx, 1>;
using InputVector = Eigen::Matrix<double, kNu, 1>;
using StateMatrix = Eigen::Matrix<double, kNx, kNx>;  ///< A = df/dx
using InputMatrix = Eigen::Matrix<double, kNx, kNu>;  ///< B = df/du

/// State indices.
namespace ix {
inline constexpr int kPx = 0;        ///< p_WB x in W [m]
inline constexpr int kPy = 1;        ///< p_WB y in W [m]
inline constexpr int kPz = 2;        ///< p_WB z in W (altitude) [m]
inline constexpr int kRoll = 3;      ///< phi [rad]
inline constexpr int kPitch = 4;     ///< theta [rad] (positive: nose down, see frames.hpp)
inline constexpr int kYaw = 5;       ///< psi [rad]
inline constexpr int kAileron = 6;   ///< right-aileron deflection delta_ar [rad]; left = -right
inline constexpr int kElevator = 7;  ///< delta_e [rad]
inline constexpr int kRudder = 8;    ///< delta_r [rad]
inline constexpr int kThrust = 9;    ///< propeller thrust delta_t [N]
inline constexpr int kVx = 10;       ///< v_B x [m/s] (body frame)
inline constexpr int kVy = 11;       ///< v_B y [m/s]
inline constexpr int kVz = 12;       ///< v_B z [m/s]
inline constexpr int kWx = 13;       ///< w_B x (roll rate) [rad/s]
inline constexpr int kWy = 14;       ///< w_B y [rad/s]
inline constexpr int kWz = 15;       ///< w_B z [rad/s]
}  // namespace ix

/// Input indices.
namespace iu {
inline constexpr int kAileronRate = 0;   ///< d(delta_ar)/dt [rad/s]
inline constexpr int kElevatorRate = 1;  ///< d(delta_e)/dt [rad/s]
inline constexpr int kRudderRate = 2;    ///< d(delta_r)/dt [rad/s]
inline constexpr int kThrottle = 3;      ///< normalized motor command u_t in [0, 1]
}  // namespace iu

}  // namespace wingswarm::core
