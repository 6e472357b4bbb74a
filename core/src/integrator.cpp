#include "wingswarm/core/integrator.hpp"

#include <algorithm>
#include <cmath>

namespace wingswarm::core {

StateVector rk4_step(const FlightModel& model, const StateVector& x, const InputVector& u,
                     double dt) {
  const StateVector k1 = model.f(x, u);
  const StateVector k2 = model.f(x + 0.5 * dt * k1, u);
  const StateVector k3 = model.f(x + 0.5 * dt * k2, u);
  const StateVector k4 = model.f(x + dt * k3, u);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

StateVector rk4_integrate(const FlightModel& model, const StateVector& x, const InputVector& u,
                          double duration, double max_step) {
  if (duration <= 0.0) return x;
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / max_step - 1e-9)));
  const double dt = duration / steps;
  StateVector y = x;
  for (int i = 0; i < steps; ++i) y = rk4_step(model, y, u, dt);
  return y;
}

}  // namespace wingswarm::core
