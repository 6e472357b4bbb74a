#pragma once
// Reads a run folder of wingswarm-sim (docs/run-folder.md) into the metrics' types: the flown
// truth, every accepted plan rebuilt as the collocation's Hermite cubic, solve and event counts.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/metrics.hpp"

namespace wingswarm::analysis {

/// Bad or missing content of a run folder: what() names the folder and the file.
class RunFolderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What config.yaml says about the run.
struct RunConfig {
  std::string scenario;  ///< box | search
  int planes = 0;
  std::uint64_t seed = 0;
  double duration = 0.0;  ///< virtual [s]
  std::string aircraft_file;
  double replan_interval = 0.2;  ///< T [s]
  double tube_radius = 0.35;     ///< rho [m]
  core::Geofence geofence;
  /// e.g. "box3": the scenario and the plane count, the key runs are grouped by.
  std::string key() const { return scenario + std::to_string(planes); }
};

/// Solves (plans.csv) and simulator events (events.csv) of a run.
struct RunCounts {
  std::uint64_t solves = 0;
  std::uint64_t usable = 0;
  std::uint64_t overruns = 0;        ///< solve wall time > T
  std::uint64_t failed = 0;          ///< not usable
  std::uint64_t sim_collisions = 0;  ///< events 2 (the simulator's 5 ms check)
  std::uint64_t sim_hull_contacts = 0;  ///< events 8 (airframe boxes, the same check)
  std::uint64_t sim_altitude = 0;    ///< events 3
  std::uint64_t sim_geofence = 0;    ///< events 4
  double wall_time = 0.0;            ///< summary.yaml [s]; 0 if the run has no summary
  /// A lab flight's chain latency, pose true to its command at the relay (summary.yaml;
  /// chain_latency.hpp) [s]; -1 for other runs.
  double chain_latency_median = -1.0, chain_latency_p99 = -1.0, chain_latency_max = -1.0;
  std::uint64_t chain_latency_samples = 0;     ///< commands traced
  std::uint64_t chain_latency_candidates = 0;  ///< commands that changed the pulses
};

struct RunFolder {
  std::string path;
  std::string name;  ///< the folder's own name
  RunConfig config;
  core::AircraftParameters aircraft;
  core::metrics::FlightRecord flight;            ///< truth.csv
  std::vector<core::metrics::PlanRecord> plans;  ///< plan_knots.csv, by plane then sequence
  RunCounts counts;
  /// Per plane (as flight.planes) and truth sample: the controller tracked a plan then
  /// (commands.csv `tracking`); empty when the folder has no commands.csv.
  std::vector<std::vector<bool>> tracking;
};

/// Where to find the aircraft file when config.yaml's path does not exist here (a folder copied
/// from another machine): empty means the project's default aircraft.
struct ReadOptions {
  std::string aircraft_override;
};

/// Reads config.yaml, truth.csv, plans.csv, plan_knots.csv and events.csv (commands.csv and
/// summary.yaml when present). @throws RunFolderError for a missing folder or file, CsvError for
/// bad CSV content.
RunFolder read_run_folder(const std::string& dir, const ReadOptions& options = {});

/// The `tracking` flags of commands.csv per plane of `flight`, on its time grid (a sample with no
/// command row counts as not tracking). @throws CsvError for bad content.
std::vector<std::vector<bool>> tracking_flags(const CsvTable& commands,
                                              const core::metrics::FlightRecord& flight);

/// Reads config.yaml only.
RunConfig read_run_config(const std::string& dir);

/// The 16 state column names of the run folder, in state order.
const std::vector<std::string>& state_columns();

/// Truth rows (t, plane, 16 states, vx_W, vy_W, vz_W) grouped into a flight record.
/// @throws CsvError naming the line if planes do not share one time grid.
core::metrics::FlightRecord flight_from_truth(const CsvTable& truth);

/// Knot rows (plane, sequence, t0, k, t, 16 states, 4 inputs) as plans, with the knot rates from
/// the nominal flight model. @throws CsvError naming the line for a plan with < 2 knots, knots
/// out of order or unevenly spaced.
std::vector<core::metrics::PlanRecord> plans_from_knots(const CsvTable& knots,
                                                        const core::AircraftParameters& aircraft);

}  // namespace wingswarm::analysis
