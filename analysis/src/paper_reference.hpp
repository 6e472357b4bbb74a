#pragma once
// The paper's published numbers that the report and the paper study print beside ours
// (seed paper: "Simulation Results", "Analysis", "Swarm Energy Density"; shared/reference/
// airframe-and-nmpc.md, "Reference numbers to reproduce").

#include <array>
#include <string_view>

namespace wingswarm::analysis::paper {

/// Minimum distance, average closest-pair distance [m] and average angle of attack [rad] of a
/// hardware flight; time-averaged SED [J/m^3]; average and maximum mass density [kg/m^3].
struct FlightNumbers {
  std::string_view key;  ///< scenario and plane count, as RunConfig::key()
  double min_distance;
  double mean_closest_pair;
  double mean_aoa;
  double sed_time_average;
  double mass_density_mean;
  double mass_density_max;
};
inline constexpr std::array<FlightNumbers, 3> kFlights = {{
    {"box3", 0.5967, 2.4498, -0.3457, 1.160, 0.0955, 0.2950},
    {"search3", 0.2984, 2.2705, -0.4934, 1.044, 0.1063, 0.3874},
    {"box4", 0.5567, 1.8259, -0.5063, 0.310, 0.0453, 0.0783},
}};

/// The simulation table: bound from `bound_trials`, sample mean of `check_trials` held out.
struct BoundNumbers {
  std::string_view key;
  int bound_trials;
  double bound;
  int check_trials;
  double sample_mean;
};
inline constexpr std::array<BoundNumbers, 2> kBounds = {{
    {"box1", 1031, 0.0517, 3799, 0.000263},
    {"box3", 2997, 0.0314, 8117, 0.00320},
}};

/// The approximate SED table (scenario parameters and the paper's result).
struct ApproxSed {
  std::string_view name;
  int agents;
  double mass;     ///< [kg]
  double speed;    ///< [m/s]
  double dims[3];  ///< [m]
  double paper;    ///< [J/m^3]
};
inline constexpr std::array<ApproxSed, 3> kApproxSed = {{
    {"Fixed-Wing", 25, 2.5, 18.0, {375.0, 375.0, 375.0}, 0.000192},
    {"Quadcopter", 10, 0.3, 2.0, {6.0, 6.0, 1.0}, 0.167},
    {"Ours (Approx)", 4, 0.12, 4.0, {7.0, 7.0, 1.5}, 0.0522},
}};

/// Hardware totals ("Analysis"): 3+ planes for 113 s, 86 crossings, 3 collisions, 5 altitude
/// violations; 93 % of tracking errors under rho = 0.35 m.
inline constexpr double kHardwareSeconds = 113.0;
inline constexpr int kHardwareCrossings = 86;
inline constexpr int kHardwareCollisions = 3;
inline constexpr int kHardwareAltitudeViolations = 5;
inline constexpr double kTrackingUnderRho = 0.93;

inline const FlightNumbers* flight(std::string_view key) {
  for (const FlightNumbers& f : kFlights) {
    if (f.key == key) return &f;
  }
  return nullptr;
}
inline const BoundNumbers* bound(std::string_view key) {
  for (const BoundNumbers& b : kBounds) {
    if (b.key == key) return &b;
  }
  return nullptr;
}

}  // namespace wingswarm::analysis::paper
