#pragma once
// `wingswarm paper`: the paper's simulation study ("Simulation Results", the bound table) with
// the one-process simulator: 1-plane and 3-plane alternating box flights, each one seeded child
// process (Ipopt's MUMPS is not safe to share across threads), the trials of every flight's plans
// counted, the Hoeffding bound from part of the flights and its sample-mean check on the rest.
// Flights are independent, so a study can be split (--seeds, --shard) and merged (--merge).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace wingswarm::analysis {

/// Default flight length of the study [s].
inline constexpr double kDefaultFlightDuration = 30.0;

/// One scenario of the study.
struct StudyScenario {
  std::string key;       ///< box1, box3
  std::string scenario;  ///< box
  int planes = 1;
  int paper_trials = 0;   ///< bound + check trials of the paper
  double bound_fraction;  ///< the paper's share of trials for the bound
};
const std::vector<StudyScenario>& study_scenarios();

struct PaperStudyOptions {
  std::string out_dir = "runs/paper";
  double flight_duration = kDefaultFlightDuration;  ///< virtual [s]
  int flights = 0;              ///< per scenario; 0: enough for the paper's trial counts
  std::uint64_t seed_from = 0;  ///< explicit seeds seed_from..seed_to (0: 1..flights)
  std::uint64_t seed_to = 0;
  int shard_index = 1;  ///< this shard k of n: flights whose index % n == k - 1
  int shard_count = 1;
  int jobs = 1;                        ///< parallel child processes
  std::vector<std::string> scenarios;  ///< keys to fly (empty: all)
  std::string aircraft;                ///< aircraft file (empty: the default)
  std::optional<double> model_error;   ///< the simulator's --model-error (empty: its default)
  std::optional<double> gust_sigma;    ///< the simulator's --gust [m/s] (empty: its default)
  std::vector<std::string> merge;      ///< study folders to merge instead of flying
  std::uint64_t split_seed = 1;        ///< of the bound / check split and the folds
  double delta = 0.01;
  bool report = false;   ///< also write the full report over all flights
  bool progress = true;  ///< progress bar on stderr
  /// Fly this invocation's flights into out_dir and write no study files (a cluster's array task:
  /// many write into one folder, one merge job writes paper.md).
  bool fly_only = false;
  /// Fly nothing: write paper.md from the flights in out_dir, refusing (naming them) if any of
  /// the planned flights is missing (the merge job of a cluster study).
  bool finish = false;
};

/// One flight of the study.
struct FlightJob {
  std::string key;
  std::string scenario;
  int planes = 1;
  std::uint64_t seed = 1;
  double duration = 0.0;
  std::string dir;  ///< its run folder
  double model_error = 0.0;  ///< truth parameters scaled by 1 + U(-e, e) (the simulator's world)
  double gust_sigma = 0.0;   ///< wind gust sigma per axis [m/s]
};

/// Flights per scenario so that the study has about the paper's trials (planes x plans with a
/// complete 2T window per flight).
int flights_for_paper(const StudyScenario& s, double flight_duration, double interval = 0.2);

/// The flights this invocation flies (after --seeds and --shard), in a fixed order.
std::vector<FlightJob> plan_study(const PaperStudyOptions& options);

/// What one flight's trials.yaml holds.
struct FlightOutcome {
  FlightJob flight;  ///< dir: where its trials.yaml is
  std::uint64_t trials = 0;
  std::uint64_t violations = 0;
  double wall_time = 0.0;  ///< of the child (simulation and counting) [s]
  double cpu_time = 0.0;   ///< CPU time of the child [s] (independent of the machine's load)
};

/// The child: flies one flight into job.dir and writes job.dir/trials.yaml.
/// @throws std::exception on any failure.
FlightOutcome fly_study_flight(const FlightJob& job, const std::string& aircraft);

/// Every flight with a trials.yaml under the study folders (duplicates of key, seed and duration
/// counted once), sorted by key and seed.
/// @throws std::runtime_error if they were flown under different model errors or gusts (a bound
/// is of one condition), naming two such flights.
std::vector<FlightOutcome> collect_outcomes(const std::vector<std::string>& study_dirs);

/// The study's table (Markdown) beside the paper's numbers, from the outcomes.
std::string study_table(const std::vector<FlightOutcome>& outcomes,
                        const PaperStudyOptions& options);

/// Runs the study (or the merge); writes out_dir/paper.md and out_dir/paper.json. Returns the
/// process exit code (non-zero if a flight failed).
int run_paper_study(const PaperStudyOptions& options);

/// The planned flights of a study folder that have no complete run (no trials.yaml).
std::vector<FlightJob> missing_flights(const PaperStudyOptions& options);

/// The study's command-line options that decide its flights and its table (not --out, --jobs,
/// --shard or the mode), so that another invocation plans the same study.
std::vector<std::string> study_arguments(const PaperStudyOptions& options);

}  // namespace wingswarm::analysis
