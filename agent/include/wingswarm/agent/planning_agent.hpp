#pragma once
// One plane's planning agent (DESIGN.md, "agent"): the receding-horizon controller with its TVLQR
// tracking, the planner's attempts for each interval, the plans it shares, and its statistics.
// No DDS, no thread of its own, no clock of its own: time, the measured state and the peers'
// plans go in; the command, the plan to publish and a status come out. The agent executable
// drives it in real time or in lockstep, and the one-process simulator drives the very same class
// in virtual time.
//
// A control cycle is update(t, measured). When it says planning_due, take_request() hands out the
// interval's problem with copies of everything it points to (the peers' plans, the initial guess,
// the warm start), solve() runs the attempts on it (it touches only the request and the agent's
// optimizers, so a driver may run it on a planning thread while update() and receive() go on), and
// finish() hands the outcome back before the interval ends, returning what to publish.
//
// The attempts of an interval, the first usable one taken:
//  1. warm: from the previous plan shifted by T and its multipliers; it gives way after
//     warm_stall_iterations if it has not removed most of its guess's infeasibility;
//  2. the retry at retry_separation (the paper's 2 rho) with the goal box widened to
//     retry_goal_box, from the same guess: a plan that keeps 0.7 m beats a stale plan running out;
//  3. cold, from the planner's straight line, only if the retry at retry_separation found none.
// A problem without a guess (the first after activation, or after the plan ran out) is solved
// cold first, then at retry_separation. After a failed interval the plan being flown is
// published again (same sequence number) so that a peer that lost it stops planning against an
// older one; with no plan left the fallback's own prediction is published instead.

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "wingswarm/core/receding_horizon_controller.hpp"
#include "wingswarm/core/trajectory_optimizer.hpp"

namespace wingswarm::agent {

/// How an agent plans; the controller's and planner's own settings included.
struct PlanningAgentSettings {
  core::RecedingHorizonSettings controller;
  core::PlannerSettings planner;
  /// Separation of the retry after a failed warm attempt [m]; 0, or above planner.separation:
  /// no such retry.
  double retry_separation = 0.7;
  /// That retry's goal-box position half-widths, at least [m].
  double retry_goal_box = 2.0;
  /// A cold retry (straight-line guess) when the warm attempt and the retry at retry_separation
  /// found no plan.
  bool retry_cold = true;
  /// Stall test of the warm attempt (PlanningProblem::stall_iterations; 0: none).
  int warm_stall_iterations = 20;
  double stall_fraction = 0.1;  ///< PlanningProblem::stall_fraction (0, 1]
  /// Publish the current plan again (or the fallback's prediction) after a failed interval.
  bool republish_on_failure = true;
  /// Run the retry at retry_separation beside the warm attempt, on a thread that lives for the
  /// solve (same outcome either way: each attempt depends only on its problem). Not with MUMPS,
  /// which is not reentrant.
  bool attempts_side_by_side = true;
  /// @throws std::invalid_argument naming the field if inconsistent.
  void validate() const;
};

/// Which attempt gave an interval's plan.
enum class Attempt : std::uint8_t { kNone = 0, kWarm, kRelaxed, kCold, kFirst };
const char* to_string(Attempt a);

/// The interval's problem with its own copies of what it points to: safe to solve on another
/// thread while the agent goes on. Move-only (the problem points into it).
class PlanRequest {
 public:
  explicit PlanRequest(const core::PlanningProblem& problem);
  PlanRequest(const PlanRequest&) = delete;
  PlanRequest& operator=(const PlanRequest&) = delete;
  PlanRequest(PlanRequest&&) = default;
  PlanRequest& operator=(PlanRequest&&) = default;
  const core::PlanningProblem& problem() const { return *problem_; }
  /// Attempts stop at this time of the solving clock [s] (+inf: none).
  double deadline = std::numeric_limits<double>::infinity();
  /// Set by the driver to stop the attempts at their next iteration (e.g. on shutdown); null: none.
  const std::atomic<bool>* cancel = nullptr;

 private:
  std::unique_ptr<core::PlanningProblem> problem_;
  std::unique_ptr<core::TrajectoryObstacleMap> obstacles_;
  std::unique_ptr<core::HermiteTrajectory> guess_;
  std::unique_ptr<core::WarmStart> warm_;
};

/// What an interval's attempts produced.
struct PlanOutcome {
  core::PlanResult result;         ///< the attempt taken (or the last one run)
  Attempt taken = Attempt::kNone;  ///< which one gave the plan; kNone: no plan
  int attempts = 0;                ///< attempts run
  bool cold_retried = false;       ///< a cold retry ran
  bool relaxed_retried = false;    ///< the retry at retry_separation ran
  bool cold_skipped = false;       ///< a cold retry was due, but that retry had the plan
  core::SolveStatus first_status = core::SolveStatus::kFailed;
  int iterations = 0;              ///< over all attempts run
  double t0 = 0.0;                 ///< the problem's [s]
  double wall_time = 0.0;          ///< on the agent's clock, all attempts [s] (0 without a clock)
  bool hit_deadline = false;       ///< an attempt was stopped by the request's deadline
};

/// What finish() gives the driver to publish.
struct Publication {
  std::optional<core::SharedPlan> plan;  ///< to send to every peer
  bool fresh = false;                    ///< a new plan (else republished or the fallback's)
};

/// Counters of one agent's life (the controller's included).
struct AgentStats {
  core::ControllerStats controller;
  std::uint64_t solves = 0;               ///< intervals planned
  std::uint64_t cold_retries = 0;         ///< cold retries run
  std::uint64_t cold_skipped = 0;         ///< due but not run: the retry at retry_separation had a plan
  std::uint64_t separation_retries = 0;   ///< retries at retry_separation run
  std::uint64_t separation_rescues = 0;   ///< of which gave the plan
  std::uint64_t republished = 0;          ///< current plans sent again after a failed interval
  std::uint64_t fallback_plans = 0;       ///< fallback predictions shared
  std::uint64_t deadline_stops = 0;       ///< intervals with an attempt stopped at the deadline
  std::uint64_t plans_received = 0;       ///< peers' plans handed to receive()
  std::uint64_t plans_rejected = 0;       ///< of which the obstacle map refused
  double solve_wall_sum = 0.0, solve_wall_max = 0.0;  ///< [s]
  double iterations_sum = 0.0;
};

class PlanningAgent {
 public:
  /// @param model the nominal flight model (must outlive the agent)
  /// @param clock a monotonic clock in seconds for solve times and deadlines; empty: none
  /// @throws std::invalid_argument for inconsistent settings.
  PlanningAgent(const core::FlightModel& model, core::AgentId id, PlanningAgentSettings settings,
                std::unique_ptr<core::ReferencePattern> reference, core::Clock clock = {});
  ~PlanningAgent();
  PlanningAgent(const PlanningAgent&) = delete;
  PlanningAgent& operator=(const PlanningAgent&) = delete;

  /// One control cycle at swarm time t [s]. Never throws; the command is finite and in limits.
  core::ControlOutput update(double t, const core::MeasuredState& measured);

  /// One control cycle at swarm time t [s] without a usable state: the controller's failsafe
  /// glide (RecedingHorizonController::failsafe). Never throws.
  core::ControlOutput failsafe(double t);

  /// What is flown at `now`, to publish when the controller says so (ControlOutput::share_flight):
  /// the plan tracked (a new number after a failsafe), else the prediction of the flight without
  /// one (the fallback, or the glide; counted as fallback_plans).
  Publication shared_flight(double now);

  /// The problem posed by the last update() that said planning_due, with its own copies
  /// (std::nullopt if none is pending).
  std::optional<PlanRequest> take_request() const;

  /// Runs the interval's attempts. May run on another thread than the other calls (one solve
  /// at a time). Never throws.
  PlanOutcome solve(const PlanRequest& request);

  /// Hands an outcome back at swarm time `now`; what to publish. Counts the statistics.
  Publication finish(PlanOutcome&& outcome, double now);

  /// A peer's plan, as received: what the obstacle map did with it.
  core::PlanRejection receive(const core::SharedPlan& plan);

  core::AgentId id() const { return controller_.id(); }
  core::CommandMode mode() const { return controller_.mode(); }
  AgentStats stats() const;
  const core::RecedingHorizonController& controller() const { return controller_; }
  const PlanningAgentSettings& settings() const { return settings_; }

 private:
  core::PlanResult attempt(core::TrajectoryOptimizer& optimizer, core::PlanningProblem problem,
                           const PlanRequest& request, bool* hit_deadline);

  PlanningAgentSettings settings_;
  core::Clock clock_;
  core::RecedingHorizonController controller_;
  std::unique_ptr<core::TrajectoryOptimizer> optimizer_;        // the planner's settings
  std::unique_ptr<core::TrajectoryOptimizer> relaxed_optimizer_;  // at retry_separation, or null
  AgentStats stats_;
};

}  // namespace wingswarm::agent
