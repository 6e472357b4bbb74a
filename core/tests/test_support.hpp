#pragma once
// Shared fixtures for core tests: the default airframe and seeded random states.

#include <random>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/flight_model.hpp"

namespace wingswarm::core::testing {

inline AircraftParameters edge540() { return load_aircraft(default_aircraft_file()); }

/// A random state anywhere in the flight envelope and beyond: any attitude short of gimbal lock,
/// flow from any direction (high angle of attack, sideslip, tail slides), fast rotation.
inline StateVector random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  StateVector x;
  x << 8.0 * u(rng), 8.0 * u(rng), 3.0 + 2.0 * u(rng),  // position
      3.0 * u(rng), 1.3 * u(rng), 3.0 * u(rng),           // roll, pitch (|pitch| < 75 deg), yaw
      0.75 * u(rng), 0.75 * u(rng), 0.75 * u(rng),        // deflections
      0.98 * (1.0 + u(rng)),                              // thrust in [0, 1.96] N
      8.0 * u(rng), 4.0 * u(rng), 6.0 * u(rng),           // body velocity, any direction
      6.0 * u(rng), 6.0 * u(rng), 6.0 * u(rng);           // body rates
  return x;
}

inline InputVector random_input(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  InputVector v;
  v << 10.0 * u(rng), 10.0 * u(rng), 10.0 * u(rng), 0.5 * (1.0 + u(rng));
  return v;
}

}  // namespace wingswarm::core::testing
