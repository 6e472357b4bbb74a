#include "wingswarm/core/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "wingswarm/core/frames.hpp"

namespace wingswarm::core {

HermiteTrajectory::HermiteTrajectory(double t0, double h, std::vector<StateVector> x,
                                     std::vector<InputVector> u, std::vector<StateVector> xdot)
    : t0_(t0), h_(h), x_(std::move(x)), u_(std::move(u)), xdot_(std::move(xdot)) {
  if (x_.size() < 2 || u_.size() != x_.size() || xdot_.size() != x_.size() || !(h_ > 0.0)) {
    throw std::invalid_argument("HermiteTrajectory needs >= 2 knots of states, inputs and rates "
                                "of equal count and h > 0");
  }
}

void HermiteTrajectory::locate(double t, int* k, double* s) const {
  const double tau = std::clamp((t - t0_) / h_, 0.0, static_cast<double>(intervals()));
  *k = std::min(static_cast<int>(std::floor(tau)), intervals() - 1);
  *s = tau - *k;
}

StateVector HermiteTrajectory::state(double t) const {
  int k = 0;
  double s = 0.0;
  locate(t, &k, &s);
  StateVector out;
  hermite<StateVector>(x_[k], xdot_[k], x_[k + 1], xdot_[k + 1], h_, s, &out);
  return out;
}

StateVector HermiteTrajectory::state_rate(double t) const {
  int k = 0;
  double s = 0.0;
  locate(t, &k, &s);
  StateVector value, rate;
  hermite<StateVector>(x_[k], xdot_[k], x_[k + 1], xdot_[k + 1], h_, s, &value, &rate);
  return rate;
}

InputVector HermiteTrajectory::input(double t) const {
  int k = 0;
  double s = 0.0;
  locate(t, &k, &s);
  return (1.0 - s) * u_[k] + s * u_[k + 1];
}

SharedPlan HermiteTrajectory::to_shared_plan(AgentId agent, std::uint32_t sequence, double stamp,
                                             double tube_radius) const {
  SharedPlan plan;
  plan.agent_id = agent;
  plan.sequence = sequence;
  plan.stamp = stamp;
  plan.start = t0_;
  plan.tube_radius = tube_radius;
  for (std::size_t k = 0; k < x_.size(); ++k) {
    PlanKnot knot;
    knot.t = h_ * static_cast<double>(k);
    knot.p_W = x_[k].segment<3>(ix::kPx);
    knot.v_W = xdot_[k].segment<3>(ix::kPx);
    knot.euler_zyx = x_[k].segment<3>(ix::kRoll);
    plan.knots.push_back(knot);
  }
  return plan;
}

HermiteTrajectory HermiteTrajectory::shifted(double dt) const {
  std::vector<StateVector> x(x_.size()), xdot(x_.size());
  std::vector<InputVector> u(u_.size());
  const double end = end_time();
  for (std::size_t k = 0; k < x_.size(); ++k) {
    const double t = t0_ + dt + h_ * static_cast<double>(k);
    if (t <= end) {
      x[k] = state(t);
      xdot[k] = state_rate(t);
      u[k] = input(t);
    } else {
      // Beyond the plan: continue at the last knot's rate (first order) with the surfaces held
      // (their rates zeroed, so they do not run past their limits) and the throttle held.
      StateVector rate = xdot_.back();
      rate.segment<3>(ix::kAileron).setZero();
      x[k] = x_.back() + (t - end) * rate;
      xdot[k] = rate;
      u[k] = u_.back();
      u[k].head<3>().setZero();
    }
  }
  return HermiteTrajectory(t0_ + dt, h_, std::move(x), std::move(u), std::move(xdot));
}

}  // namespace wingswarm::core
