#pragma once
// The flat-plate flight model with propeller backwash of Basescu & Moore (ICRA 2020), as
// revisited in the paper's "Dynamics Model" section (its equation (1) and the surface forces).
//
// Choices where the published equations are ambiguous or wrong (shared/reference, "Pitfalls"):
//  1. Sign: a plate's normal force opposes its normal velocity through the air,
//     f_n = -1/2 C_n rho |v_s|^2 S (the published formula has no minus sign).
//  2. and 3. Angle of attack: the 3-D incidence of the flow on the plate, sin(alpha) = v_s,z/|v_s|,
//     with the full 3-D |v_s|^2 as the dynamic pressure. Then
//       f_n = -1/2 (2 sin alpha) rho |v_s|^2 S = -rho S v_s,z |v_s|,
//     which equals the paper's atan2 form whenever the flow has no spanwise part, is correct for
//     flow from behind (tail slides), and is smooth: no atan2, no division by the airspeed.
//     |v_s| is smoothed as sqrt(|v_s|^2 + eps^2) so that derivatives exist at zero airspeed.
//  4. 16 states (the left aileron is the dependent -delta_ar, never a state).
//  5. The velocity state is body-frame v_B, so that v_B' = f/m - w x v_B (the paper's equation)
//     is exactly right; the position rate is R_WB v_B.
// Backwash from actuator-disk theory, v_bw = (sqrt(|v_p|^2 + 2 delta_t/(rho S_disk)) - |v_p|) e_x
// with v_p the flow at the propeller hub, scaled by each surface's gamma.

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <vector>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/dual.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/state.hpp"
#include "wingswarm/core/vec3.hpp"

namespace wingswarm::core {

/// What one plate sees and produces at a state (for diagnostics, tests and logs).
struct SurfaceForce {
  Eigen::Vector3d v_S;        ///< velocity of the centre of pressure through the air, surface frame [m/s]
  Eigen::Vector3d normal_B;   ///< plate normal in B
  double normal_force = 0.0;  ///< f_n along the normal [N]
  Eigen::Vector3d force_B;    ///< [N]
  Eigen::Vector3d moment_B;   ///< about the centre of mass [N m]
  double angle_of_attack = 0.0;  ///< atan2(v_S,z, v_S,x) [rad] (for logs only)
};

/// The immutable model: parameters plus precomputed per-surface constants.
class FlightModel {
 public:
  /// @throws std::invalid_argument if the parameters are not physical.
  explicit FlightModel(AircraftParameters parameters);

  const AircraftParameters& parameters() const { return p_; }

  /// x' = f(x, u).
  StateVector f(const StateVector& x, const InputVector& u) const;

  /// x' = f(x, u) with its exact Jacobians A = df/dx and B = df/du (automatic differentiation on
  /// the model's small blocks; see docs/performance.md for why).
  void linearize(const StateVector& x, const InputVector& u, StateVector* xdot, StateMatrix* a,
                 InputMatrix* b) const;

  /// The Hessian over z = (x, u) of the weighted dynamics w^T f(x, u), exact (nested forward AD
  /// on the same blocks as linearize). `hessian` is a full symmetric 20 x 20 matrix.
  void weighted_hessian(const StateVector& x, const InputVector& u, const StateVector& w,
                        Eigen::Matrix<double, kNz, kNz>* hessian) const;

  /// Every plate's velocity, force and moment.
  std::vector<SurfaceForce> surface_forces(const StateVector& x, const InputVector& u) const;

  /// Total aerodynamic plus thrust force and moment in B, without gravity [N], [N m].
  void wrench(const StateVector& x, const InputVector& u, Eigen::Vector3d* force_B,
              Eigen::Vector3d* moment_B) const;

  /// The model on any scalar type: x[16], u[4] in, xdot[16] out.
  template <class S>
  void dynamics(const S* x, const S* u, S* xdot) const;

  /// Per-surface constants, precomputed from the parameters.
  struct Plate {
    Eigen::Matrix3d r_BS0;     ///< surface frame at zero deflection, in B (columns: chord, span, normal)
    Eigen::Vector3d r_h_B;     ///< hinge or centroid [m]
    Eigen::Vector3d r_s_S;     ///< hinge to centre of pressure, surface frame [m]
    double rho_s = 0.0;        ///< air density times effective area [kg/m]
    double gamma = 0.0;        ///< backwash coefficient
    int deflection_index = -1; ///< state index of its deflection, -1 if fixed
    double deflection_sign = 1.0;  ///< -1 for the left aileron
    bool needs_thrust_input() const { return deflection_index >= 0 || gamma != 0.0; }
  };
  const std::vector<Plate>& plates() const { return plates_; }

  /// Backwash speed |v_bw| at the propeller for body velocity v_B, body rates w_B, thrust [m/s].
  template <class S>
  S backwash_speed(const Vec3<S>& v_B, const Vec3<S>& w_B, const S& thrust) const;

  /// Force and moment (in B) of one plate. delta and delta_rate are its signed deflection and
  /// deflection rate; bw is the backwash speed.
  template <class S>
  void plate_wrench(const Plate& plate, const Vec3<S>& v_B, const Vec3<S>& w_B, const S& delta,
                    const S& delta_rate, const S& bw, Vec3<S>* force_B, Vec3<S>* moment_B) const;

 private:
  AircraftParameters p_;
  std::vector<Plate> plates_;
  Eigen::Matrix3d inertia_inv_;
  double eps2_ = 0.0;         // airspeed_epsilon^2
  double thrust_eps2_ = 0.0;  // thrust_epsilon^2
  double disk_coeff_ = 0.0;   // 2 / (rho S_disk)
};

// ---------------------------------------------------------------------------------------------
// Templated implementation (header-only so that any scalar type can instantiate it).

template <class S>
S FlightModel::backwash_speed(const Vec3<S>& v_B, const Vec3<S>& w_B, const S& thrust) const {
  const Vec3<S> v_p = v_B + cross(w_B, p_.prop_position_B);
  const S vp2 = dot(v_p, v_p) + eps2_;
  // Smooth positive part of the thrust: the actuator disk only accelerates the flow.
  const S thrust_pos = 0.5 * (thrust + sqrt(thrust * thrust + thrust_eps2_));
  return sqrt(vp2 + disk_coeff_ * thrust_pos) - sqrt(vp2);
}

template <class S>
void FlightModel::plate_wrench(const Plate& plate, const Vec3<S>& v_B, const Vec3<S>& w_B,
                               const S& delta, const S& delta_rate, const S& bw,
                               Vec3<S>* force_B, Vec3<S>* moment_B) const {
  // Air-relative velocity of the body point at the hinge, plus backwash along x_B (eq. 4).
  Vec3<S> v_h = v_B + cross(w_B, plate.r_h_B);
  if (plate.gamma != 0.0) v_h.x += plate.gamma * bw;

  if (plate.deflection_index < 0) {
    // Fixed plate: surface frame = r_BS0, centre of pressure at r_h.
    const Vec3<S> n_B(plate.r_BS0.col(2));
    const Vec3<S> v_S(dot(Vec3<S>(plate.r_BS0.col(0)), v_h), dot(Vec3<S>(plate.r_BS0.col(1)), v_h),
                      dot(n_B, v_h));
    const S speed = sqrt(dot(v_S, v_S) + eps2_);
    const S f_n = -plate.rho_s * v_S.z * speed;
    *force_B = f_n * n_B;
    *moment_B = cross(plate.r_h_B, *force_B);
    return;
  }

  // Actuated plate: surface frame R_BS = R_BS0 Ry(delta), rotating about its span axis y_S.
  const S c = cos(delta), s = sin(delta);
  // Columns of Ry(delta): (c, 0, -s), (0, 1, 0), (s, 0, c).
  const Eigen::Vector3d e0 = plate.r_BS0.col(0), e1 = plate.r_BS0.col(1), e2 = plate.r_BS0.col(2);
  const Vec3<S> x_S = Vec3<S>(c * e0.x() - s * e2.x(), c * e0.y() - s * e2.y(), c * e0.z() - s * e2.z());
  const Vec3<S> z_S = Vec3<S>(s * e0.x() + c * e2.x(), s * e0.y() + c * e2.y(), s * e0.z() + c * e2.z());
  const Vec3<S> y_S(S(e1.x()), S(e1.y()), S(e1.z()));
  // Surface-frame velocity: R^T (v_h) + (R^T w + w_s) x r_s, w_s = delta_rate e_y.
  const Vec3<S> w_S(dot(x_S, w_B), dot(y_S, w_B) + delta_rate, dot(z_S, w_B));
  const Vec3<S> v_S = Vec3<S>(dot(x_S, v_h), dot(y_S, v_h), dot(z_S, v_h)) +
                      cross(w_S, plate.r_s_S);
  const S speed = sqrt(dot(v_S, v_S) + eps2_);
  const S f_n = -plate.rho_s * v_S.z * speed;
  *force_B = f_n * z_S;
  // Lever arm l = r_h + R r_s.
  const Vec3<S> lever = Vec3<S>(S(plate.r_h_B.x()), S(plate.r_h_B.y()), S(plate.r_h_B.z())) +
                        Vec3<S>(plate.r_s_S.x() * x_S.x + plate.r_s_S.y() * y_S.x +
                                    plate.r_s_S.z() * z_S.x,
                                plate.r_s_S.x() * x_S.y + plate.r_s_S.y() * y_S.y +
                                    plate.r_s_S.z() * z_S.y,
                                plate.r_s_S.x() * x_S.z + plate.r_s_S.y() * y_S.z +
                                    plate.r_s_S.z() * z_S.z);
  *moment_B = cross(lever, *force_B);
}

template <class S>
void FlightModel::dynamics(const S* x, const S* u, S* xdot) const {
  const Vec3<S> v_B(x[ix::kVx], x[ix::kVy], x[ix::kVz]);
  const Vec3<S> w_B(x[ix::kWx], x[ix::kWy], x[ix::kWz]);
  const S& roll = x[ix::kRoll];
  const S& pitch = x[ix::kPitch];
  const S& thrust = x[ix::kThrust];

  // Kinematics: r' = R_WB v_B, Euler rates from body rates.
  const Mat3<S> r_WB = rotation_from_euler(roll, pitch, x[ix::kYaw]);
  const Vec3<S> p_dot = r_WB * v_B;
  const Vec3<S> e_dot = euler_rates(roll, pitch, w_B);
  xdot[ix::kPx] = p_dot.x;
  xdot[ix::kPy] = p_dot.y;
  xdot[ix::kPz] = p_dot.z;
  xdot[ix::kRoll] = e_dot.x;
  xdot[ix::kPitch] = e_dot.y;
  xdot[ix::kYaw] = e_dot.z;

  // Actuators: surfaces integrate their rate commands; thrust is first order.
  xdot[ix::kAileron] = u[iu::kAileronRate];
  xdot[ix::kElevator] = u[iu::kElevatorRate];
  xdot[ix::kRudder] = u[iu::kRudderRate];
  xdot[ix::kThrust] = p_.thrust_a * thrust + p_.thrust_b * u[iu::kThrottle];

  // Forces and moments in B.
  const S bw = backwash_speed(v_B, w_B, thrust);
  Vec3<S> force(thrust, S(0.0), S(0.0));  // propeller thrust along x_B, through the CG
  Vec3<S> moment(S(0.0), S(0.0), S(0.0));
  for (const Plate& plate : plates_) {
    Vec3<S> f_i, m_i;
    if (plate.deflection_index < 0) {
      plate_wrench(plate, v_B, w_B, S(0.0), S(0.0), bw, &f_i, &m_i);
    } else {
      const S delta = plate.deflection_sign * x[plate.deflection_index];
      const S delta_rate = plate.deflection_sign * u[plate.deflection_index - ix::kAileron];
      plate_wrench(plate, v_B, w_B, delta, delta_rate, bw, &f_i, &m_i);
    }
    force += f_i;
    moment += m_i;
  }

  // Rigid body: v_B' = f/m + g_B - w x v_B; w' = J^-1 (m - w x J w).
  const double inv_m = 1.0 / p_.mass;
  const double g = p_.gravity;
  // Gravity in B: -g R_WB^T e_z = -g (third row of R_WB).
  const Vec3<S> g_B(-g * r_WB.m[2][0], -g * r_WB.m[2][1], -g * r_WB.m[2][2]);
  const Vec3<S> v_dot = inv_m * force + g_B - cross(w_B, v_B);
  const Vec3<S> jw = mul(p_.inertia, w_B);
  const Vec3<S> w_dot = mul(inertia_inv_, moment - cross(w_B, jw));
  xdot[ix::kVx] = v_dot.x;
  xdot[ix::kVy] = v_dot.y;
  xdot[ix::kVz] = v_dot.z;
  xdot[ix::kWx] = w_dot.x;
  xdot[ix::kWy] = w_dot.y;
  xdot[ix::kWz] = w_dot.z;
}

}  // namespace wingswarm::core
