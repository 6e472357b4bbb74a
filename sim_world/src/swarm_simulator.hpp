#pragma once
// The one-process swarm simulator (DESIGN.md, "Two ways to run a swarm", 2.): N planes, each with
// its own receding-horizon controller and optimizer, a world that integrates the same flight
// model (optionally with perturbed parameters, wind gusts and mocap-like noise), and a message
// model for the plans planes share. Virtual time, deterministic for a seed.
//
// Solves and virtual time: a controller poses the problem for interval i+1 at the start of
// interval i (from its predicted state x_hat_0); the simulator solves it at once, with virtual
// time standing still, and the controller switches to the result at the end of interval i. The
// solve's wall time is measured and compared with T (an overrun is counted), but never changes
// what happens: the optimizer gets no clock, and its budget is its iteration limit.

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/receding_horizon_controller.hpp"
#include "wingswarm/core/trajectory_optimizer.hpp"

namespace wingswarm::sim {

/// The physical world.
struct WorldSettings {
  double physics_step = 0.005;     ///< RK4 step of the truth, collision checks [s]
  double mocap_rate = 100.0;       ///< pose samples per second [Hz]
  double position_noise = 5e-4;    ///< mocap position noise, sigma per axis [m]
  double attitude_noise = 2e-3;    ///< mocap attitude noise, sigma per body axis [rad]
  double model_error = 0.05;       ///< truth parameters scaled by 1 + U(-e, e) each [-]
  double gust_sigma = 0.1;         ///< wind per axis, stationary sigma (Ornstein-Uhlenbeck) [m/s]
  double gust_time_constant = 1.0; ///< [s]
  double launch_position_noise = 0.05;  ///< sigma per axis of the throw position [m]
  double launch_speed_noise = 0.2;      ///< sigma of the throw speed [m/s]
  double launch_attitude_noise = 0.05;  ///< sigma per Euler angle of the throw [rad]
  double launch_lead = 0.4;        ///< throws start this far before the activation plane [m]
};

/// Plans between planes: each (plan, receiver) message is lost with probability `loss`; else it
/// arrives after delay + U(0, jitter), or, with probability `reorder`, reorder_hold later still
/// (after the sender's next plan, which the receiver then holds: the late one is rejected as out
/// of order). All draws from one seeded stream, in a fixed order.
struct MessageSettings {
  double loss = 0.0;    ///< probability that one receiver misses one plan [-]
  double delay = 0.01;  ///< transport delay [s] (>= one physics step)
  double jitter = 0.0;  ///< extra delay, uniform in [0, jitter] [s]
  double reorder = 0.0; ///< probability that a message is held back by reorder_hold [-]
  double reorder_hold = 0.25;  ///< [s], > T makes it arrive after the sender's next plan
};

/// Which pattern, how many planes, how long.
struct ScenarioSettings {
  std::string name = "box";     ///< box | search
  int planes = 3;
  double duration = 120.0;      ///< [s]
  double altitude = 2.0;        ///< of plane 0's pattern [m]
  double altitude_step = 0.2;   ///< each next plane's pattern this much higher [m]
  double corner_radius = 1.5;   ///< box corners [m]
};

/// What the simulator does while an interval waits for its cold retry (SimConfig::speculation).
enum class Speculation {
  kOff,     ///< waits
  kOn,      ///< flies on in a branch as if the cold retry fails, kept if it does
  kAlways,  ///< kOn, also when the cold retry has already ended, each branch flown one interval
            ///< on at least (for tests: both ways out of a branch, whatever the machine's speed)
};

const char* to_string(Speculation s);
/// "off", "on" or "always". @throws std::invalid_argument naming the text otherwise.
Speculation parse_speculation(const std::string& text);

struct SimConfig {
  std::string aircraft_file;
  std::uint64_t seed = 1;
  ScenarioSettings scenario;
  WorldSettings world;
  MessageSettings messages;
  core::RecedingHorizonSettings controller;
  core::PlannerSettings planner;
  core::Geofence geofence;
  double geofence_inset = 0.35;  ///< planner position bounds this far inside the fence [m]
  double tracking_threshold = 0.35;  ///< rho, for the tracking-error statistic [m]
  /// A failed warm-started solve is retried once from the straight-line guess (same interval;
  /// both solves count in the measured wall time).
  bool retry_cold = true;
  /// The cold retry starts on a second thread (with its own optimizer) beside the warm attempt,
  /// and the retry at retry_separation beside the cold retry. The attempt taken is the same as
  /// one after the other (the first usable, in that order), and so are the multipliers left for
  /// the next warm start and every count: runs are identical bit for bit, only sooner on a
  /// machine with a second core. Not with MUMPS, which is not reentrant (one after the other).
  /// With the cold retry's gate (the default) it is the retry at retry_separation that starts
  /// beside the warm attempt, and the cold retry runs after it (cold_gate_iterations).
  bool parallel_attempts = true;
  /// With parallel attempts: when the warm attempt has failed and the retry at retry_separation
  /// has ended while the cold retry still runs, the simulation flies on meanwhile in a copy (a
  /// branch, planning on the first core) as if the cold retry fails, which it mostly does after
  /// running to its limit. When it ends, the branch is kept if it failed, and thrown away if it
  /// gave the plan (the flight goes back to that interval). Runs are identical bit for bit to
  /// kOff but for the wall-clock columns and overrun events (docs/controller.md). Only without
  /// the cold retry's gate (cold_gate_iterations = 0): with it, the cold retry runs after the
  /// retry at retry_separation and no interval waits for a cold retry on another thread.
  Speculation speculation = Speculation::kOn;
  /// A solve still failed (after the cold retry) is retried once more, from the same guess, at
  /// this smaller separation (a second optimizer per plane): a plan that keeps 0.7 m beats a
  /// stale plan running out and a fallback flying blind. Equal to the planner's separation: the
  /// retry only widens the goal box. 0 (or above the planner's separation): no such retry. [m]
  double retry_separation = 0.7;
  /// ... and with the goal box's position half-widths widened to at least this [m] (a goal one
  /// horizon ahead on the pattern, behind a peer, is what many encounters cannot reach). At 2 m
  /// the terminal position is held by the terminal cost alone, within the geofence: over seeds
  /// 1-5 of box3, box4 and search3 (120 s) 94 % of these retries gave a plan, against 63 % at
  /// 0.5 m, and no collision was left (docs/controller.md).
  double retry_goal_box = 2.0;
  /// Iteration limits of the three attempts (warm, cold retry, retry at retry_separation); 0: the
  /// planner's max_iterations. For experiments: attempts that ran to the full limit took two
  /// thirds of a 3-plane box's solve time, but a warm limit of 40 turned encounters that needed
  /// more into failure streaks and collisions (5 in 15 runs against 3; docs/controller.md).
  int warm_max_iterations = 0;
  int cold_max_iterations = 0;
  int relaxed_max_iterations = 0;
  /// The cold retry's gate (PlanningProblem::gate_iterations; 0: none): after this many
  /// iterations the cold retry goes on only if the retry at retry_separation found no plan. With
  /// that retry's plan in hand, a cold retry this long has mostly run to its limit without one;
  /// without it, the cold retry keeps the full limit, as the interval has nothing else to fly.
  /// At 1, the default, a failed warm attempt is followed by the retry at retry_separation, and
  /// the cold retry runs on only if that one fails: an encounter the warm attempt cannot solve
  /// is flown at the paper's 2 rho = 0.7 m rather than after a cold retry that mostly runs to its
  /// limit. At 1 the gate's answer is known before the cold retry would start, and a cold retry
  /// whose gate is closed is not started (its one iteration would end at the gate). Over seeds
  /// 1-5 of the 3- and 4-plane boxes this took a third of the iterations and left no collision
  /// (docs/controller.md, "The retry at 0.7 m before the cold one").
  int cold_gate_iterations = 1;
  /// The stall tests of the warm attempt and of the cold retry (PlanningProblem::stall_iterations,
  /// stall_fraction; 0: none): an attempt that has not removed most of its guess's infeasibility
  /// after this many iterations gives way to the next attempt. The last attempt never stalls.
  /// Over seeds 1-5 of box3, box4 and search3 (120 s) the warm test at 20 left the collision count
  /// as it was (2 in 15 runs) and cut a 3-plane box's CPU by a third; the cold test as well
  /// doubled it to 4, as more encounters were flown on the 0.7 m retry's plans (docs/controller.md).
  int warm_stall_iterations = 20;
  int cold_stall_iterations = 0;
  double stall_fraction = 0.1;
  /// Goals are moved off peers' plans that pass within separation + this of them (the goal
  /// deconfliction's clearance, never below the controller's goal_clearance) [m].
  double goal_clearance_margin = 0.4;
  /// After a failed solve the plan being flown is sent again (same sequence number, same
  /// message model), so that a peer that lost it stops planning against an older one; with no
  /// plan left, the fallback's own prediction over one horizon is sent instead.
  bool republish_on_failure = true;
  /// Replanning phases: plane i (from 0) replans at (i mod G) T / G (rounded to control periods)
  /// + m T, G = replan_phases; 0: one phase per plane (all replan in turn, each against the
  /// others' newest plans), 1: all at once.
  int replan_phases = 0;
  /// The fallback flies back to the plane's pattern altitude (else it holds its altitude).
  bool fallback_to_pattern_altitude = true;
  /// The fallback turns back toward the centre once this close to the geofence's sides [m].
  double fallback_return_margin = 1.0;
  std::string out_dir;           ///< run folder; empty: none
  /// Defaults for an airframe (planner defaults, geofence as constraints, no CPU-time budget).
  static SimConfig defaults(const std::string& aircraft_file);
  void validate() const;
};

/// Per-plane outcome.
struct PlaneSummary {
  core::AgentId id = 0;
  core::ControllerStats controller;
  std::uint64_t tracking_samples = 0;
  std::uint64_t tracking_within = 0;     ///< samples with error < tracking_threshold
  double tracking_error_mean = 0.0;      ///< [m]
  double tracking_error_max = 0.0;       ///< [m]
  std::uint64_t solves = 0;
  std::uint64_t overruns = 0;            ///< solves whose wall time exceeded T
  std::uint64_t retries = 0;             ///< cold retries after a failed warm solve
  /// Of which stopped at their gate, or not started behind a closed gate of 1 iteration.
  std::uint64_t retries_gated = 0;
  std::uint64_t separation_retries = 0;  ///< retries at retry_separation
  std::uint64_t separation_rescues = 0;  ///< of which gave a usable plan
  std::uint64_t republished = 0;         ///< current plans sent again after a failed solve
  std::uint64_t fallback_plans = 0;      ///< fallback predictions shared (no plan left)
  double solve_wall_mean = 0.0;          ///< [s]
  double solve_wall_max = 0.0;           ///< [s]
  double iterations_mean = 0.0;
  std::uint64_t altitude_violations = 0;
  std::uint64_t geofence_violations = 0;
  double time_outside = 0.0;             ///< [s]
  std::uint64_t plans_received = 0;
  std::uint64_t plans_lost = 0;
  std::uint64_t plans_held_back = 0;     ///< messages to this plane held back (reordering)
  std::uint64_t plans_rejected = 0;      ///< received plans the obstacle map refused (older etc.)
  double tracking_fraction() const {
    return tracking_samples == 0 ? 0.0
                                 : static_cast<double>(tracking_within) / tracking_samples;
  }
};

/// The run's outcome.
struct SimResult {
  std::vector<PlaneSummary> planes;
  double duration = 0.0;                 ///< virtual [s]
  double wall_time = 0.0;                ///< [s]
  double cpu_time = 0.0;                 ///< the process's CPU time over the run, all threads [s]
  double min_distance = 0.0;             ///< smallest centre distance of any pair [m] (inf: 1 plane)
  double mean_closest_pair = 0.0;        ///< time mean of the closest pair's centre distance [m]
  double min_box_distance = 0.0;         ///< smallest airframe-box (hull) distance [m]
  double min_part_distance = 0.0;        ///< smallest distance between airframe parts [m]
  /// Pair contacts: rising edges of the intersection of airframe parts (the aircraft's
  /// airframe_parts; its airframe box when it names none).
  std::uint64_t collisions = 0;
  std::uint64_t hull_contacts = 0;       ///< rising edges of airframe-box intersection
  std::uint64_t pair_crossings = 0;      ///< pairs coming within 1 m (rising edges)
  /// SimConfig::speculation: branches flown while a cold retry ran, and of those thrown away.
  std::uint64_t speculations = 0;
  std::uint64_t speculations_rolled_back = 0;
  double real_time_factor() const { return wall_time > 0.0 ? duration / wall_time : 0.0; }
  std::uint64_t altitude_violations() const;
  std::uint64_t geofence_violations() const;
  double tracking_fraction() const;      ///< over all planes' samples
  std::uint64_t overruns() const;
};

/// Runs one simulation; writes the run folder when config.out_dir is set.
/// @throws std::invalid_argument for a bad config, std::runtime_error for I/O errors.
SimResult run_simulation(const SimConfig& config);

/// Writes SimConfig as YAML (the run folder's config.yaml).
std::string to_yaml(const SimConfig& config);

/// The paper's minimum and average closest-pair distances [m] for a scenario and plane count
/// (box 3: 0.597 / 2.45, search 3: 0.298 / 2.27, box 4: 0.557 / 1.83); false if it has none.
bool paper_distances(const std::string& scenario, int planes, double* min_distance,
                     double* mean_closest_pair);

/// The printed summary (text) and the run folder's summary.yaml.
std::string summary_text(const SimConfig& config, const SimResult& result);
std::string summary_yaml(const SimConfig& config, const SimResult& result);

}  // namespace wingswarm::sim
