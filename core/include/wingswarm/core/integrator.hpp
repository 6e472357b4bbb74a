#pragma once
// Fixed-step fourth-order Runge-Kutta integration of the flight model, input held constant over
// the step (zero-order hold, as a 50 Hz command stream is).

#include "wingswarm/core/flight_model.hpp"

namespace wingswarm::core {

/// One RK4 step of length dt [s] from x with input u held.
StateVector rk4_step(const FlightModel& model, const StateVector& x, const InputVector& u,
                     double dt);

/// Integrates over duration [s] in steps of at most max_step [s] with u held.
StateVector rk4_integrate(const FlightModel& model, const StateVector& x, const InputVector& u,
                          double duration, double max_step);

}  // namespace wingswarm::core
