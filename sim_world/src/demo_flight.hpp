#pragma once
// Open-loop flights of one plane from trim: level flight, a level turn and a throttle-cut glide,
// with a printed summary and a run folder of CSV files.

#include <string>
#include <vector>

#include "wingswarm/core/flight_model.hpp"

namespace wingswarm::sim {

/// One flown segment and what it showed.
struct SegmentSummary {
  std::string name;
  double duration = 0.0;          ///< [s]
  double airspeed_start = 0.0;    ///< [m/s]
  double airspeed_end = 0.0;      ///< [m/s]
  double altitude_change = 0.0;   ///< [m]
  double max_path_error = 0.0;    ///< largest distance from the ideal trimmed path [m]
  double throttle = 0.0;
  double angle_of_attack = 0.0;   ///< wing, at the start [rad]
  std::string csv;                ///< file written
};

/// Settings of the demonstration.
struct DemoSettings {
  double airspeed = 4.0;       ///< [m/s]
  double turn_radius = 2.0;    ///< [m], > 0 turns left
  double level_duration = 5.0; ///< [s]
  double glide_duration = 10.0;
  double step = 0.002;         ///< RK4 step [s]
  double log_rate = 100.0;     ///< [Hz]
};

/// Flies the three segments; writes DIR/<segment>.csv when out_dir is not empty.
/// @throws std::runtime_error if a trim fails or a file cannot be written.
std::vector<SegmentSummary> fly_demo(const core::FlightModel& model, const DemoSettings& settings,
                                     const std::string& out_dir);

}  // namespace wingswarm::sim
