#pragma once
// The paper's trajectory tracking (section "Trajectory Tracking"): discrete-time time-varying LQR
// along a planned trajectory.
//
// Along the plan, on a grid t_k = t0 + k dt (dt the tracking period, the last step shorter so that
// the grid ends at the plan's end), the flight model is linearized exactly at (x^d(t_k), u^d(t_k))
// and discretized with the input held over the step (zero-order hold, as the 50 Hz command stream
// is): [A_k B_k; 0 I] = expm([A_c B_c; 0 0] dt_k). The error e_k = x_k - x^d_k then obeys
// e_{k+1} ~ A_k e_k + B_k (u_k - u^d_k), and minimizing sum_k e_k' Q e_k + du_k' R du_k + e_N' Q_f e_N
// gives, backwards from S_N = Q_f,
//   K_k     = (R + B_k' S_{k+1} B_k)^-1 B_k' S_{k+1} A_k,
//   S_k     = Q + A_k' S_{k+1} (A_k - B_k K_k),
//   u_k     = u^d_k - K_k (x_k - x^d_k).
// The paper prints u_k = K_k (x_k - x^d_k) + u^d_k (the sign is wrong for the K it defines: with that
// K, +K e pushes the error up, not down) and writes the recursion for S_{k-1} with a matrix P_k
// where S_k belongs (P is not defined anywhere) and A_k, B_k where A_{k-1}, B_{k-1} belong; the
// forms above are the standard derivation (dynamic programming on the quadratic cost-to-go
// e' S_k e) and are what the tests check against a batch least-squares LQR solution.
//
// Angles in the error: roll and yaw differences are wrapped to (-pi, pi] (a plan and a state a
// full turn apart in yaw are the same attitude).

#include <Eigen/Core>

#include <vector>

#include "wingswarm/core/flight_model.hpp"
#include "wingswarm/core/trajectory.hpp"

namespace wingswarm::core {

using GainMatrix = Eigen::Matrix<double, kNu, kNx>;  ///< K: input correction per state error

/// Diagonal TVLQR weights. Defaults: shared/reference/airframe-and-nmpc.md.
struct TvlqrWeights {
  StateVector q;        ///< Q diagonal: 25 position [1/m^2], 50 Euler [1/rad^2], 2 the rest
  InputVector r;        ///< R diagonal: 0.1 surface rates [s^2/rad^2], 25 throttle
  StateVector q_final;  ///< Q_f diagonal: 100 position and Euler, 1 the rest
  /// The reference's weights.
  static TvlqrWeights reference();
  /// Throws std::invalid_argument unless Q, Q_f >= 0 and R > 0.
  void validate() const;
};

/// Zero-order-hold discretization of x' = A x + B u over dt [s]: A_d = e^{A dt},
/// B_d = int_0^dt e^{A s} ds B (by the matrix exponential of the augmented system).
void discretize_zoh(const StateMatrix& a, const InputMatrix& b, double dt, StateMatrix* a_d,
                    InputMatrix* b_d);

/// Result of a finite-horizon discrete Riccati recursion over N steps.
struct RiccatiSolution {
  std::vector<GainMatrix> k;   ///< K_0 .. K_{N-1}
  std::vector<StateMatrix> s;  ///< S_0 .. S_N (S_N = Q_f)
};

/// The backward recursion above for time-varying (A_k, B_k), k = 0..N-1.
/// @throws std::invalid_argument if the sizes disagree.
RiccatiSolution solve_discrete_riccati(const std::vector<StateMatrix>& a,
                                       const std::vector<InputMatrix>& b, const StateMatrix& q,
                                       const Eigen::Matrix<double, kNu, kNu>& r,
                                       const StateMatrix& q_final);

/// The state error x - x_d with roll and yaw wrapped to (-pi, pi].
StateVector tracking_error(const StateVector& x, const StateVector& x_desired);

/// A TVLQR policy along one plan: the plan, the grid and a gain per grid step. Immutable once
/// designed; evaluating it allocates nothing.
class TvlqrPolicy {
 public:
  TvlqrPolicy() = default;

  /// Designs the policy along `plan` with grid step `step` [s] (the tracking period).
  /// @throws std::invalid_argument for an empty plan, a step <= 0 or invalid weights.
  static TvlqrPolicy design(const FlightModel& model, const HermiteTrajectory& plan,
                            const TvlqrWeights& weights, double step);

  bool empty() const { return times_.empty(); }
  const HermiteTrajectory& plan() const { return plan_; }
  double start_time() const { return plan_.start_time(); }
  double end_time() const { return plan_.end_time(); }

  /// u = u_d(t) - K(t) (x - x_d(t)), with plan and gain interpolated linearly between grid times
  /// (t clamped to the plan's span). Not saturated: the caller applies the actuator limits.
  InputVector control(double t, const StateVector& x) const;
  /// The gain at t, interpolated between grid times.
  GainMatrix gain(double t) const;

  const std::vector<double>& grid_times() const { return times_; }
  const std::vector<GainMatrix>& gains() const { return gains_; }
  /// Cost-to-go matrices S_k at the grid times (S_N = Q_f).
  const std::vector<StateMatrix>& cost_to_go() const { return cost_to_go_; }

 private:
  HermiteTrajectory plan_;
  std::vector<double> times_;         // grid t_0 .. t_N [s]
  std::vector<GainMatrix> gains_;     // K_0 .. K_{N-1}
  std::vector<StateMatrix> cost_to_go_;
};

}  // namespace wingswarm::core
