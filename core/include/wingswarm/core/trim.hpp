#pragma once
// Trim: steady level flight and steady level turns at a given airspeed, found by damped Newton
// on the exact derivatives of the flight model.

#include <string>

#include "wingswarm/core/flight_model.hpp"

namespace wingswarm::core {

/// A trimmed flight condition.
struct TrimResult {
  bool converged = false;
  StateVector x = StateVector::Zero();  ///< at the origin, yaw 0
  InputVector u = InputVector::Zero();  ///< surface rates 0, throttle in [0, 1] if feasible
  double residual = 0.0;                ///< max |x'| of the balanced components at the solution
  int iterations = 0;
  double wing_angle_of_attack = 0.0;    ///< atan2(v_S,z, v_S,x) of the right wing [rad]; < 0 lifts
  double flight_path_angle = 0.0;       ///< climb angle of the velocity [rad]
  std::string message;                  ///< why it failed, when it did
  /// True when converged with throttle strictly inside (0, 1) and deflections inside their limits.
  bool feasible(const AircraftParameters& p) const;
};

/// Steady level flight at airspeed [m/s] (wings level, heading along x_W).
TrimResult trim_level_flight(const FlightModel& model, double airspeed);

/// Steady, coordinated (no sideslip) level turn at airspeed [m/s] and radius [m];
/// radius > 0 turns left (counter-clockwise seen from above), radius < 0 turns right.
TrimResult trim_level_turn(const FlightModel& model, double airspeed, double radius);

/// Steady straight glide with throttle 0 at airspeed [m/s]: solves pitch, elevator and the
/// flight-path angle.
TrimResult trim_glide(const FlightModel& model, double airspeed);

}  // namespace wingswarm::core
