#include "wingswarm/core/tvlqr.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace wingswarm::core {

TvlqrWeights TvlqrWeights::reference() {
  TvlqrWeights w;
  w.q << 25, 25, 25, 50, 50, 50, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2;
  w.r << 0.1, 0.1, 0.1, 25;
  w.q_final << 100, 100, 100, 100, 100, 100, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1;
  return w;
}

void TvlqrWeights::validate() const {
  if (!q.allFinite() || !r.allFinite() || !q_final.allFinite() || (q.array() < 0).any() ||
      (q_final.array() < 0).any()) {
    throw std::invalid_argument("TVLQR weights: Q and Q_f must be finite and >= 0");
  }
  if ((r.array() <= 0).any()) throw std::invalid_argument("TVLQR weights: R must be > 0");
}

void discretize_zoh(const StateMatrix& a, const InputMatrix& b, double dt, StateMatrix* a_d,
                    InputMatrix* b_d) {
  Eigen::Matrix<double, kNz, kNz> m = Eigen::Matrix<double, kNz, kNz>::Zero();
  m.topLeftCorner<kNx, kNx>() = a * dt;
  m.topRightCorner<kNx, kNu>() = b * dt;
  const Eigen::Matrix<double, kNz, kNz> e = m.exp();
  *a_d = e.topLeftCorner<kNx, kNx>();
  *b_d = e.topRightCorner<kNx, kNu>();
}

RiccatiSolution solve_discrete_riccati(const std::vector<StateMatrix>& a,
                                       const std::vector<InputMatrix>& b, const StateMatrix& q,
                                       const Eigen::Matrix<double, kNu, kNu>& r,
                                       const StateMatrix& q_final) {
  if (a.size() != b.size()) throw std::invalid_argument("Riccati: A and B counts differ");
  const std::size_t n = a.size();
  RiccatiSolution out;
  out.k.resize(n);
  out.s.resize(n + 1);
  out.s[n] = q_final;
  for (std::size_t j = n; j-- > 0;) {
    const StateMatrix& s1 = out.s[j + 1];
    const Eigen::Matrix<double, kNu, kNx> bts = b[j].transpose() * s1;
    const Eigen::Matrix<double, kNu, kNu> g = r + bts * b[j];
    // g is symmetric positive definite because R > 0 and S >= 0.
    out.k[j] = g.ldlt().solve(bts * a[j]);
    StateMatrix s = q + a[j].transpose() * s1 * (a[j] - b[j] * out.k[j]);
    out.s[j] = 0.5 * (s + s.transpose());  // keep S exactly symmetric against round-off
  }
  return out;
}

StateVector tracking_error(const StateVector& x, const StateVector& x_desired) {
  StateVector e = x - x_desired;
  for (const int i : {ix::kRoll, ix::kYaw}) {
    e(i) = std::remainder(e(i), 2.0 * std::numbers::pi);
  }
  return e;
}

TvlqrPolicy TvlqrPolicy::design(const FlightModel& model, const HermiteTrajectory& plan,
                                const TvlqrWeights& weights, double step) {
  if (plan.empty()) throw std::invalid_argument("TVLQR: empty plan");
  if (!(step > 0.0)) throw std::invalid_argument("TVLQR: step must be > 0");
  weights.validate();
  TvlqrPolicy p;
  p.plan_ = plan;
  const double t0 = plan.start_time(), t1 = plan.end_time();
  const double span = t1 - t0;
  // Whole tracking periods, then one shorter step to the end (dropped if it is a sliver).
  const int whole = std::max(1, static_cast<int>(std::floor(span / step + 1e-9)));
  p.times_.reserve(static_cast<std::size_t>(whole) + 2);
  for (int k = 0; k <= whole; ++k) p.times_.push_back(std::min(t1, t0 + step * k));
  if (t1 - p.times_.back() > 1e-3 * step) {
    p.times_.push_back(t1);
  } else {
    p.times_.back() = t1;
  }
  const std::size_t n = p.times_.size() - 1;
  std::vector<StateMatrix> a(n);
  std::vector<InputMatrix> b(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = p.times_[k];
    StateVector xdot;
    StateMatrix ac;
    InputMatrix bc;
    model.linearize(plan.state(t), plan.input(t), &xdot, &ac, &bc);
    discretize_zoh(ac, bc, p.times_[k + 1] - t, &a[k], &b[k]);
  }
  const RiccatiSolution sol = solve_discrete_riccati(
      a, b, weights.q.asDiagonal().toDenseMatrix(), weights.r.asDiagonal().toDenseMatrix(),
      weights.q_final.asDiagonal().toDenseMatrix());
  p.gains_ = sol.k;
  p.cost_to_go_ = sol.s;
  return p;
}

GainMatrix TvlqrPolicy::gain(double t) const {
  if (gains_.empty()) return GainMatrix::Zero();
  // K_k holds over [t_k, t_{k+1}); interpolate toward K_{k+1} inside the step.
  const auto it = std::upper_bound(times_.begin(), times_.end(), t);
  if (it == times_.begin()) return gains_.front();
  const std::size_t k = static_cast<std::size_t>(it - times_.begin()) - 1;
  if (k + 1 >= gains_.size()) return gains_.back();
  const double s = (t - times_[k]) / (times_[k + 1] - times_[k]);
  return (1.0 - s) * gains_[k] + s * gains_[k + 1];
}

InputVector TvlqrPolicy::control(double t, const StateVector& x) const {
  if (empty()) return InputVector::Zero();
  const double tc = std::clamp(t, start_time(), end_time());
  return plan_.input(tc) - gain(tc) * tracking_error(x, plan_.state(tc));
}

}  // namespace wingswarm::core
