#pragma once
// The paper's metrics of one run folder and of a scenario's runs together (the report's tables),
// computed with core's metrics and Hoeffding bound.

#include <cstdint>
#include <string>
#include <vector>

#include "run_folder_reader.hpp"
#include "wingswarm/core/hoeffding.hpp"
#include "wingswarm/core/metrics.hpp"

namespace wingswarm::analysis {

struct AnalysisSettings {
  /// rho, epsilon and T of the tube test; T < 0 (the default) takes T from each run's config and
  /// rho < 0 takes the run's tube radius.
  core::metrics::TubeSettings tube{-1.0, 0.15, -1.0};
  double crossing_enter = core::metrics::kCrossingEnter;  ///< a crossing starts within this [m]
  double crossing_rearm = core::metrics::kCrossingRearm;  ///< and re-arms beyond this [m]
  double min_airspeed = 1.0;     ///< samples slower than this have no angle of attack [m/s]
  double delta = 0.01;           ///< 1 - confidence of the bound
  double bound_fraction = 0.25;  ///< share of the cross-validation units that make the bound
  int folds = 30;                ///< cross-validation folds (at most one per unit)
  std::uint64_t seed = 1;        ///< of the random splits
};

/// The metrics of one run.
struct RunAnalysis {
  std::string name;
  std::string path;
  RunConfig config;
  double span = 0.0;  ///< airframe span from the aircraft file [m]
  double mass = 0.0;  ///< [kg]
  std::string aircraft_name;
  std::vector<double> t;             ///< sample times [s]
  double flown = 0.0;                ///< time covered by the samples [s]
  core::metrics::TubeSettings tube;  ///< as used
  core::metrics::DistanceStats distances;
  std::vector<core::metrics::PairDistances> pair_distances;
  std::uint64_t crossings = 0;
  std::vector<core::metrics::Contact> contacts;  ///< airframe parts intersecting
  std::uint64_t hull_contacts = 0;               ///< airframe boxes intersecting (near misses)
  core::metrics::ViolationCounts violations;  ///< summed over planes
  double mean_aoa = 0.0;                      ///< [rad]
  std::vector<double> tracking_errors;        ///< all planes [m]
  std::vector<core::metrics::PlanDeviation> deviations;
  std::vector<core::FlightTrials> plane_trials;  ///< per plane ("<run>/plane <id>")
  core::FlightTrials trials;                     ///< whole run
  std::vector<core::metrics::SwarmDensitySample> sed;
  core::metrics::SeriesStats sed_stats;
  core::metrics::SeriesStats mass_stats;
  RunCounts counts;
  /// Positions per plane for the trajectory figure: planes x samples.
  std::vector<std::vector<Eigen::Vector3d>> positions;
  std::vector<core::AgentId> plane_ids;
};

RunAnalysis analyse_run(const RunFolder& run, const AnalysisSettings& settings);

/// Trials of the bound from a flight's plan deviations: plans with a complete tube window.
core::FlightTrials count_trials(const std::vector<core::metrics::PlanDeviation>& deviations,
                                const std::string& name);

/// The bound and its check over the flights of one scenario.
struct BoundStudy {
  std::string units;  ///< "flights" or "planes of one flight"
  std::vector<core::FlightTrials> unit_trials;
  core::HoeffdingBound all;                      ///< from every trial
  bool has_split = false;                        ///< >= 2 units: a bound / held-out split
  core::CrossValidationFold split;               ///< bound_fraction of the units vs the rest
  std::vector<core::CrossValidationFold> folds;  ///< one unit held out each
};
/// @throws std::invalid_argument if the units have no trial at all.
BoundStudy bound_study(std::vector<core::FlightTrials> units, std::string units_name,
                       double bound_fraction, int folds, std::uint64_t seed, double delta);

/// A scenario's runs together.
struct ScenarioSummary {
  std::string key;
  std::string scenario;
  int planes = 0;
  std::vector<std::size_t> runs;  ///< indices into the analysed runs
  double flown = 0.0;             ///< [s]
  double min_distance = 0.0;      ///< [m], +inf with one plane
  std::string min_distance_run;
  double mean_closest_pair = 0.0;          ///< sample-weighted over runs [m]
  double mean_aoa = 0.0;                   ///< sample-weighted [rad]
  double sed_mean = 0.0, sed_max = 0.0;    ///< [J/m^3]
  double mass_mean = 0.0, mass_max = 0.0;  ///< [kg/m^3]
  std::uint64_t collisions = 0, sim_collisions = 0, crossings = 0, altitude = 0, geofence = 0;
  std::uint64_t hull_contacts = 0, sim_hull_contacts = 0;
  std::uint64_t solves = 0, overruns = 0, failed = 0;
  double wall_time = 0.0;  ///< simulation wall time, summed [s]
  std::uint64_t tracking_samples = 0;
  double tracking_under_rho = 0.0;  ///< fraction of tracking errors <= rho
  double tracking_median = 0.0, tracking_p95 = 0.0, tracking_max = 0.0;  ///< [m]
  double rho = 0.35;
  bool has_bound = false;
  BoundStudy bound;
};

/// Groups runs by scenario key (in order of first appearance) and sums them up.
std::vector<ScenarioSummary> summarise(const std::vector<RunAnalysis>& runs,
                                       const AnalysisSettings& settings);

}  // namespace wingswarm::analysis
