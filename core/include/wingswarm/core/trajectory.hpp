#pragma once
// A planned trajectory as the Hermite-Simpson collocation defines it: knots at t0 + k h with
// states x_k, inputs u_k and state derivatives f_k = f(x_k, u_k); between knots the state is the
// cubic Hermite interpolant of (x_k, f_k, x_{k+1}, f_{k+1}) (whose midpoint is the collocation
// point x_c) and the input is linear (its midpoint is u_c).

#include <Eigen/Core>

#include <vector>

#include "wingswarm/core/state.hpp"
#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::core {

/// Value, first and second time derivative of a cubic Hermite segment at s in [0, 1] of a segment
/// of duration h, from end values p0, p1 and end derivatives d0, d1 (per unit time).
template <class V>
void hermite(const V& p0, const V& d0, const V& p1, const V& d1, double h, double s, V* value,
             V* rate = nullptr, V* accel = nullptr) {
  const double s2 = s * s, s3 = s2 * s;
  *value = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * p1 +
           (s3 - s2) * h * d1;
  if (rate != nullptr) {
    *rate = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * h * d0 + (-6 * s2 + 6 * s) * p1 +
             (3 * s2 - 2 * s) * h * d1) / h;
  }
  if (accel != nullptr) {
    *accel = ((12 * s - 6) * p0 + (6 * s - 4) * h * d0 + (-12 * s + 6) * p1 + (6 * s - 2) * h * d1) /
             (h * h);
  }
}

/// A plan: the optimizer's output, sampled at any time.
class HermiteTrajectory {
 public:
  HermiteTrajectory() = default;
  /// @throws std::invalid_argument unless sizes agree, there are >= 2 knots and h > 0.
  HermiteTrajectory(double t0, double h, std::vector<StateVector> x, std::vector<InputVector> u,
                    std::vector<StateVector> xdot);

  bool empty() const { return x_.empty(); }
  double start_time() const { return t0_; }
  double end_time() const { return t0_ + h_ * static_cast<double>(intervals()); }
  double time_step() const { return h_; }
  int intervals() const { return static_cast<int>(x_.size()) - 1; }
  double knot_time(int k) const { return t0_ + h_ * k; }

  /// State at swarm time t (clamped to the plan's span).
  StateVector state(double t) const;
  /// Input at t (linear between knots, clamped).
  InputVector input(double t) const;
  /// State derivative dx/dt of the interpolant at t (clamped).
  StateVector state_rate(double t) const;

  const std::vector<StateVector>& knot_states() const { return x_; }
  const std::vector<InputVector>& knot_inputs() const { return u_; }
  const std::vector<StateVector>& knot_rates() const { return xdot_; }

  /// The plan as peers see it: knot positions, position rates (world frame) and attitudes.
  SharedPlan to_shared_plan(AgentId agent, std::uint32_t sequence, double stamp,
                            double tube_radius) const;

  /// The same plan started dt later: knots re-sampled at t0 + dt + k h (beyond the end the last
  /// knot's rate is extrapolated); used as the warm start of the next solve.
  HermiteTrajectory shifted(double dt) const;

 private:
  void locate(double t, int* k, double* s) const;
  double t0_ = 0.0;
  double h_ = 0.0;
  std::vector<StateVector> x_;
  std::vector<InputVector> u_;
  std::vector<StateVector> xdot_;
};

}  // namespace wingswarm::core
