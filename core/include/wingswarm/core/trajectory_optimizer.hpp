#pragma once
// The paper's trajectory generation (section "Trajectory Generation"): Hermite-Simpson direct
// transcription with one free time step h, state and input bounds, a box around the predicted
// start state and one around the goal, a quadratic cost, and trajectory-obstacle constraints
// against peers' plans (section "Trajectory Obstacle Constraints"), solved with Ipopt using exact
// sparse first and second derivatives.
//
// Decision variables z = [x_0, u_0, x_1, u_1, ..., x_N, u_N, h]. For each interval k < N:
//   x_k - x_{k+1} + h/6 (f_k + 4 f_c,k + f_{k+1}) = 0,
//   x_c,k = (x_k + x_{k+1})/2 + h (f_k - f_{k+1})/8,  u_c,k = (u_k + u_{k+1})/2.
// Cost: sum_{k<N} (x_k - x_ref)' Q (x_k - x_ref) + (u_k - u_ref)' R (u_k - u_ref)
//       + (x_N - x_goal)' Q_f (x_N - x_goal).
//
// Collision pairing (which (k, l) of the paper's ||p_k - p^j_l|| - d >= 0 are constrained):
//  - kInterpolated (default): each own knot k against peer j's plan evaluated at the same swarm
//    time t_k = t0 + k h (the peer's Hermite curve; it moves with h). One row per (k, peer). To
//    hold the separation between knots too, the bound is inflated by the largest dip possible
//    between two knots: ||p_k - p^j(t_k)||^2 >= (d + a h^2/8)^2 + (V h/2)^2, with V a bound on the
//    relative speed and a on the relative acceleration (docs/planner.md derives it).
//  - kWindow: the paper's form, own knot k against every peer knot l with |t_l - t_k| <= window
//    (times from the initial guess, fixed during the solve); an infinite window is the paper's
//    every-pair form, which treats the peer's whole path as a static obstacle.
// A broad phase (FCL, capsules around the swept segments of the initial guess and of each peer's
// plan) drops peers that cannot come within reach of this solve. With the interpolated pairing it is
// time-aware: own segment k against the peer's over the same span, and only the knots of segments
// that meet get rows; a solution closer to a peer at a knot without a row is solved again with it.

#include <Eigen/Core>

#include <atomic>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "wingswarm/core/flight_model.hpp"
#include "wingswarm/core/trajectory.hpp"
#include "wingswarm/core/trajectory_obstacle_map.hpp"

namespace wingswarm::core {

enum class CollisionPairing { kInterpolated, kWindow };

/// The shape of one trajectory-obstacle row.
enum class CollisionForm {
  /// The paper's ||p_k - q|| >= D, written ||p_k - q||^2 - D^2 >= 0. Exact but concave: with it
  /// active, Ipopt keeps regularising an indefinite Hessian and converges slowly.
  kSphere,
  /// n_k' (p_k - q) >= D with n_k the unit direction from the peer to the own knot in the initial
  /// guess (the previous plan, when warm): a separating plane, inside the sphere's exterior, so it
  /// is conservative and never weaker; linear in p_k, so it adds no negative curvature; and it
  /// keeps each encounter on the side the previous plan chose (no dithering between replans).
  kHalfSpace,
  /// Half-space when the problem has an initial guess (the previous plan, which already keeps its
  /// separation, so its normals are good), sphere when it is solved cold from a straight line
  /// (whose normals through a conflict would be arbitrary).
  kAuto,
};

/// Everything the transcription and the solver need, with units. Defaults: shared/reference.
/// Ipopt's linear solver (PlannerSettings::linear_solver).
enum class LinearSolver { kStructured, kMumps };

struct PlannerSettings {
  int intervals = 10;          ///< N (knots x_0..x_N)
  double h_min = 0.001;        ///< [s]
  double h_max = 0.2;          ///< [s]
  StateVector q;               ///< running state weights (diagonal of Q)
  InputVector r;               ///< running input weights (diagonal of R)
  StateVector q_final;         ///< terminal weights (diagonal of Q_f)
  StateVector initial_box;     ///< delta_i: |x_0 - x_start| <= delta_i
  StateVector final_box;       ///< delta_f: |x_N - x_goal| <= delta_f
  /// Elastic final box: the position and attitude entries of the final box are kept with an
  /// exact (L1) penalty of this much cost per metre or radian outside it, instead of as hard
  /// bounds; 0: hard bounds (the paper's). A goal that a peer's plan passes through, or one out
  /// of reach, then costs a plan that ends short of it instead of an infeasible problem; while
  /// the box can be met (the penalty above the box's multipliers) the plan is the hard box's.
  double final_box_penalty = 1000.0;
  /// Elastic position bounds: on each axis where the start lies within elastic_bound_margin of a
  /// position bound, that bound is kept at every later knot with an exact penalty of this much
  /// cost per metre outside, not as a hard bound (a plane past a bound has no plan that is back
  /// inside at the next knot); 0: hard everywhere. Above final_box_penalty: the fence first.
  double position_bound_penalty = 1e4;
  double elastic_bound_margin = 0.5;  ///< [m]
  StateVector x_min, x_max;    ///< state bounds (x_0 is bounded by its box only)
  InputVector u_min, u_max;    ///< input bounds
  double separation = 0.7;     ///< d between plan centres [m]
  /// Recovery from inside the separation [m/s^2] (kInterpolated pairing). A peer already closer
  /// than d to the start (its plan arrived late or was lost, both planes' solves failed, a gust)
  /// makes every plan violate d. With a > 0 that peer's rows ask instead for the gap to open:
  /// at t = t_k - t0, D_k >= g_0 - |delta_i,p| + g'_0 t + a t^2 / 2 (g_0 the gap at the start,
  /// g'_0 its rate there, the start box's position radius taken off), until that reaches the
  /// knot's usual bound; knot 0 gets no row (the start box decides it). 0 (or kWindow): such a
  /// problem is refused as infeasible at once, as no plan can keep d.
  double separation_recovery_acceleration = 4.0;
  CollisionPairing pairing = CollisionPairing::kInterpolated;
  CollisionForm collision_form = CollisionForm::kAuto;
  double pairing_window = std::numeric_limits<double>::infinity();  ///< kWindow only [s]
  double own_speed_bound = 8.0;      ///< for the between-knot margin [m/s]
  double acceleration_bound = 15.0;  ///< relative acceleration bound for the margin [m/s^2]
  double broad_phase_slack = 2.0;    ///< how far a solution may move from its initial guess [m]
  int max_iterations = 200;
  double cpu_time_budget = 1.0;      ///< Ipopt's max_cpu_time [s]
  double wall_time_budget = 0.0;     ///< stop after this much clock time [s]; 0: none
  double tolerance = 1e-5;           ///< Ipopt tol (scaled NLP error)
  double constraint_tolerance = 1e-8;  ///< Ipopt constr_viol_tol (defects)
  /// Ipopt's acceptable stop: 3 consecutive iterates with scaled NLP error below this, defects
  /// below 1e-7 and relative objective change below acceptable_objective_change. Encounters with
  /// active trajectory-obstacle constraints converge linearly near the end (the constraints are
  /// concave); a feasible plan within 0.1 % of the optimal cost is what the controller needs.
  double acceptable_tolerance = 5e-2;
  double acceptable_objective_change = 1e-3;
  double warm_start_mu_init = 1e-6;  ///< Ipopt mu_init when warm-starting multipliers
  /// The factorization of Ipopt's KKT systems: kStructured, our frontal LDL' along the
  /// transcription's stages (core/kkt_ldl.hpp, behind Ipopt's MA27 interface), or kMumps.
  LinearSolver linear_solver = LinearSolver::kStructured;
  /// Extra Ipopt options (name -> value as text), e.g. {"derivative_test", "second-order"}.
  std::map<std::string, std::string> ipopt_options;

  /// The reference defaults for an airframe (deflection, thrust and rate limits from it).
  static PlannerSettings defaults(const AircraftParameters& aircraft);
  /// Throws std::invalid_argument naming the field if inconsistent.
  void validate() const;
};

/// Loads planner settings from YAML on top of the defaults. @throws ConfigError.
PlannerSettings load_planner_settings(const std::string& path, const AircraftParameters& aircraft);

/// What a usable solve leaves for warm-starting the next one: its final bound, defect and
/// trajectory-obstacle multipliers. Data owned by the caller, passed in with the next problem.
struct WarmStart {
  Eigen::VectorXd z_lower, z_upper, lambda_defects;
  /// Trajectory-obstacle multipliers by (own knot, peer), interpolated pairing only.
  std::map<std::pair<int, AgentId>, double> lambda_collision;
  int intervals = 0;  ///< N of the solve that left them
  double h = 0.0;     ///< its time step [s]
  bool valid = false;
};

/// One planning request.
struct PlanningProblem {
  double t0 = 0.0;                                  ///< swarm time of knot 0 [s]
  StateVector x_start = StateVector::Zero();        ///< predicted start state x_hat_0
  StateVector x_goal = StateVector::Zero();         ///< goal state x_f
  StateVector x_ref = StateVector::Zero();          ///< running-cost reference state
  InputVector u_ref = InputVector::Zero();          ///< running-cost reference input
  double h_guess = 0.1;                             ///< initial guess of h [s]
  const TrajectoryObstacleMap* obstacles = nullptr; ///< peers' plans, may be null
  /// Initial guess, usually the previous plan: sampled at t0 + k h (h from the guess) and, past
  /// its end, continued by flying the model with its last input held. Null: a straight line.
  const HermiteTrajectory* initial_guess = nullptr;
  /// Multipliers to warm-start Ipopt from (usually those the previous plan's solve left), shifted
  /// by multiplier_shift seconds; null (or not valid, or another N): a cold start of the duals.
  const WarmStart* warm_start = nullptr;
  double multiplier_shift = 0.0;  ///< [s]
  /// Iteration limit of this solve; 0: the settings' max_iterations. A caller with a second
  /// attempt in reserve can let the first fail fast.
  int max_iterations = 0;
  /// Stall test, for a caller with another attempt in reserve: at iteration `stall_iterations`
  /// (0: never) the solve stops (status kBudgetExceeded) if Ipopt is in its restoration phase or
  /// the primal infeasibility is still above `stall_fraction` times its value at the guess (and
  /// above the constraint tolerance). In the simulator, warm attempts that ended without a plan
  /// had removed a median of a quarter of their initial infeasibility by iteration 10 and then
  /// ran 90-200 iterations; those that converged had removed 99.9 % (docs/controller.md).
  int stall_iterations = 0;
  double stall_fraction = 0.1;
  /// Read once per iteration if set, from the solving thread; true: the solve stops (status
  /// kFailed, "cancelled"). For a caller running attempts on other threads whose result it may
  /// no longer need.
  const std::atomic<bool>* cancel = nullptr;
  /// The solve stops (status kBudgetExceeded) once the optimizer's clock reads this [s]; +inf,
  /// or an optimizer without a clock: never. A real-time caller's end of the interval.
  double deadline = std::numeric_limits<double>::infinity();
};

enum class SolveStatus { kSolved, kAcceptable, kInfeasible, kBudgetExceeded, kFailed };
const char* to_string(SolveStatus s);

/// What a solve produced. A plan is present only when status is kSolved or kAcceptable.
struct PlanResult {
  SolveStatus status = SolveStatus::kFailed;
  HermiteTrajectory plan;
  int iterations = 0;
  double solve_time = 0.0;        ///< [s] (injected clock if any, else Ipopt's CPU time)
  double max_defect = 0.0;        ///< largest |defect| at the returned point
  /// Smallest trajectory-obstacle row value (>= 0: met) [m] for half-space rows, [m^2] for spheres.
  double min_clearance_margin = std::numeric_limits<double>::infinity();
  int collision_constraints = 0;
  int peers_considered = 0;       ///< peers kept by the broad phase
  /// Solves run again because the solution came too close to a peer at a knot the time-aware
  /// broad phase had left without a row (0-2).
  int broad_phase_misses = 0;
  int peers_total = 0;
  /// Peers that were inside the separation at the start, whose rows asked for a growing gap
  /// (PlannerSettings::separation_recovery_rate).
  int recovering_peers = 0;
  /// How far the plan's end lies outside the final box, largest entry [m or rad] (elastic box).
  double final_box_excess = 0.0;
  /// How far the plan leaves the position bounds, largest [m] (elastic bounds near the edges).
  double bound_excess = 0.0;
  double cost = 0.0;
  bool stopped_at_deadline = false;  ///< PlanningProblem::deadline passed
  /// What this solve leaves for warm-starting the next (valid when usable()).
  WarmStart warm_start;
  std::string message;
  bool usable() const {
    return status == SolveStatus::kSolved || status == SolveStatus::kAcceptable;
  }
};

/// A monotonic clock in seconds, injected so that core reads no wall clock of its own.
using Clock = std::function<double()>;

class TrajectoryNlp;

/// Solves PlanningProblems with one reusable Ipopt application. One instance solves one problem
/// at a time; separate instances may solve at the same time on different threads with
/// LinearSolver::kStructured (our factorization keeps its state in Ipopt's arrays and thread-local
/// scratch), not with kMumps (Debian's sequential MUMPS is not reentrant). A solve's result
/// depends only on the problem (its warm start included) and the settings: the optimizer keeps
/// no algorithm state between solves, only Ipopt's reusable application.
class TrajectoryOptimizer {
 public:
  /// @throws std::invalid_argument for inconsistent settings, std::runtime_error if Ipopt fails
  /// to initialise.
  TrajectoryOptimizer(const FlightModel& model, PlannerSettings settings, Clock clock = {});
  ~TrajectoryOptimizer();
  TrajectoryOptimizer(const TrajectoryOptimizer&) = delete;
  TrajectoryOptimizer& operator=(const TrajectoryOptimizer&) = delete;

  /// Never throws for a bad solve: the status says what happened.
  PlanResult solve(const PlanningProblem& problem);

  const PlannerSettings& settings() const { return settings_; }
  const FlightModel& model() const { return model_; }


 private:
  const FlightModel& model_;
  PlannerSettings settings_;
  Clock clock_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wingswarm::core
