#pragma once
// The one-process swarm simulator (DESIGN.md, "Two ways to run a swarm", 2.): the World of N
// planes, one PlanningAgent per plane (the very class each wingswarm-agent process drives), and
// a message model for the plans the agents share. Virtual time, deterministic for a seed: for
// studies (the paper's thousands of trials) and fast tests.
//
// Solves and virtual time: an agent poses the problem for interval i+1 at the start of interval
// i (from its predicted state x_hat_0); the simulator solves it at once, with virtual time
// standing still, and the agent switches to the result at the end of interval i. The solve's
// wall time is measured and compared with T (an overrun is counted), but never changes what
// happens: the optimizer gets no deadline, and its budget is its iteration limit.
// Plans and states pass through their DDS wire form (float knots, nanosecond stamps) as they do
// between processes, so that a distributed lockstep flight is the same flight.

#include <cstdint>
#include <string>
#include <vector>

#include "wingswarm/agent/agent_log.hpp"
#include "wingswarm/agent/planning_agent.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "world.hpp"

namespace wingswarm::sim {

using SimConfig = agent::SwarmConfig;
using agent::AgentLog;
using agent::RunFolder;

/// Per-plane outcome.
struct PlaneSummary {
  core::AgentId id = 0;
  agent::AgentStats agent;
  std::uint64_t tracking_samples = 0;
  std::uint64_t tracking_within = 0;     ///< samples with error < tracking_threshold
  double tracking_error_mean = 0.0;      ///< [m]
  double tracking_error_max = 0.0;       ///< [m]
  std::uint64_t overruns = 0;            ///< solves whose wall time exceeded T
  double solve_wall_mean = 0.0;          ///< [s]
  double iterations_mean = 0.0;
  std::uint64_t altitude_violations = 0;
  std::uint64_t geofence_violations = 0;
  double time_outside = 0.0;             ///< [s]
  std::uint64_t plans_lost = 0;          ///< messages to this plane lost
  std::uint64_t plans_held_back = 0;     ///< messages to this plane held back (reordering)
  double tube_max = 0.0;                 ///< largest tube radius it measured and published [m]
  double tube_mean = 0.0;                ///< its mean over the plans it published [m]
  std::uint64_t tube_plans = 0;          ///< plans the mean is over
  /// Intervals that got a usable plan, of those planned [-].
  double usable_fraction() const {
    return agent.solves == 0 ? 0.0
                             : static_cast<double>(agent.controller.accepted) / agent.solves;
  }
  double tracking_fraction() const {
    return tracking_samples == 0 ? 0.0 : static_cast<double>(tracking_within) / tracking_samples;
  }
};

/// The run's outcome.
struct SimResult {
  std::vector<PlaneSummary> planes;
  WorldTotals world;
  double duration = 0.0;                 ///< flown [s]
  double wall_time = 0.0;                ///< [s]
  double cpu_time = 0.0;                 ///< the process's CPU time over the run, all threads [s]
  double real_time_factor() const { return wall_time > 0.0 ? duration / wall_time : 0.0; }
  std::uint64_t altitude_violations() const;
  std::uint64_t geofence_violations() const;
  double tracking_fraction() const;      ///< over all planes' samples
  double usable_fraction() const;        ///< over all planes' intervals
  std::uint64_t overruns() const;
};

/// Runs one simulation; writes the run folder when config.out_dir is set.
/// @throws std::invalid_argument for a bad config, std::runtime_error for I/O errors.
SimResult run_simulation(const SimConfig& config);

/// The paper's minimum and average closest-pair distances [m] for a scenario and plane count
/// (box 3: 0.597 / 2.45, search 3: 0.298 / 2.27, box 4: 0.557 / 1.83); false if it has none.
bool paper_distances(const std::string& scenario, int planes, double* min_distance,
                     double* mean_closest_pair);

/// The printed summary (text) and the run folder's summary.yaml.
std::string summary_text(const SimConfig& config, const SimResult& result);
std::string summary_yaml(const SimConfig& config, const SimResult& result);

}  // namespace wingswarm::sim
