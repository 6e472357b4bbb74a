#pragma once
// The paper's receding-horizon NMPC (section "Nonlinear Model Predictive Control") around the
// TVLQR tracker, for one plane. Pure algorithm: time is an argument, the solver is the caller's.
//
// Every interval of length T the controller
//   1. at the interval start t_i switches to the plan solved for t_i (if it arrived and is usable),
//   2. simulates its own closed-loop policy forward over [t_i, t_i + T] from the current estimate
//      to get x_hat_0, and poses the next problem from x_hat_0 with t0 = t_i + T
//      (planning_problem()), which the caller solves while the interval is flown and hands back
//      with accept() before t_i + T.
// Between switches it tracks the current plan with TVLQR at the control period. Deflections and
// thrust are the controller's own integrated states (the plane does not measure them): each cycle
// integrates the commanded surface rates and the first-order thrust model, and the command sent
// is the deflection to be reached at the end of the cycle.
// Failures: a missing, late or unusable result keeps the current plan, tracked until its end;
// after that a fallback (LQR about level trim at cruise speed: wings level, altitude driven into
// the safe band, throttle for airspeed; near the edge of the flight volume it turns back toward
// its centre) flies until a solve succeeds again. Commands are always
// finite and inside the actuator limits.
// No state (failsafe()): the controller dead-reckons on its nominal model. For failsafe_coast it
// flies on as before from the dead-reckoned state (the coast: the plan peers hold stays true, a
// late frame or a short occlusion costs nothing). Past it the plane glides wings level at the
// glide trim's deflections with the throttle off, open loop; the controller drops the plan and
// any answer (both were made for a state it no longer knows) and shares the glide's prediction
// instead (fallback_shared_plan()). The first update() with a valid state after that poses a
// problem from that state at once, for the first switch time at least T ahead; until that plan
// takes over it flies the dropped plan again if the plane is back inside its tube (a short gap,
// e.g. Motive restarting), else the fallback.
// Activation: passive (holding the launch trim's deflections and throttle) until the estimated
// position crosses the half-space n . p >= offset, as the hand-launched planes of the paper did.

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>

#include "wingswarm/core/flight_model.hpp"
#include "wingswarm/core/scenario.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/core/hoeffding.hpp"
#include "wingswarm/core/trajectory_obstacle_map.hpp"
#include "wingswarm/core/trajectory_optimizer.hpp"
#include "wingswarm/core/tvlqr.hpp"

namespace wingswarm::core {

struct RecedingHorizonSettings {
  double replan_interval = 0.2;     ///< T [s]
  double control_period = 0.02;     ///< tracking period (50 Hz) [s]
  double prediction_step = 0.01;    ///< RK4 step of the x_hat_0 prediction [s]
  double tube_radius = 0.35;        ///< rho: the tube assumed, and its floor when measured [m]
  /// The tube measured online from this plane's own tracking (its min_radius is tube_radius),
  /// published with each plan; peers keep the excess over rho as extra separation.
  OnlineTubeSettings tube;
  /// The paper's epsilon: a plan's second window, (T, 2T] from its start, after the next plan took
  /// over, is held against rho + epsilon (how far a peer still planning against the superseded
  /// plan may find the plane). The published tube is the larger of the first window's radius and
  /// the second's less epsilon. [m]
  double tube_epsilon = 0.15;
  /// Without a state (failsafe()), the plan is flown on from the dead-reckoned state this long;
  /// then it is dropped and the glide flown and shared. One interval: the span over which a
  /// plan's tube is measured (past it the dead reckoning's error is unmeasured). [s]
  double failsafe_coast = 0.2;
  double cruise_speed = 4.0;        ///< trim speed of goals and fallback [m/s]
  double horizon = 1.0;             ///< goal look-ahead and initial guess of N h [s]
  TvlqrWeights weights = TvlqrWeights::reference();
  /// Activation half-space n . p_W >= offset (n need not be unit; -inf offset: active at once).
  Eigen::Vector3d activation_normal = Eigen::Vector3d::UnitX();
  double activation_offset = -std::numeric_limits<double>::infinity();  ///< [m]
  /// Replanning phase: switch times are replan_phase + m T on the swarm clock (the first one at
  /// or after activation). Planes with different phases replan in turn, each against the others'
  /// newest plans, so that of two plans flown at the same time one was planned against the other
  /// (planes replanning at the same instant each plan against the other's previous plan).
  /// NaN: the first switch at activation.
  double replan_phase = std::numeric_limits<double>::quiet_NaN();  ///< [s]
  double safe_z_min = 1.5;          ///< safe altitude band of the fallback [m]
  double safe_z_max = 3.0;          ///< [m]
  /// Altitude the fallback returns to (clamped into the safe band), e.g. the plane's own pattern
  /// altitude, so that planes on fallback keep their vertical lanes. NaN: hold the current
  /// altitude inside the band.
  double fallback_altitude = std::numeric_limits<double>::quiet_NaN();  ///< [m]
  double fallback_altitude_error_limit = 0.5;  ///< altitude error the fallback acts on, clamped [m]
  /// Outside the rectangle return_center +- return_half_extent (W, x and y) the fallback does not
  /// hold wings level but turns toward return_center (heading error clamped to
  /// fallback_heading_error_limit): a plane that flies wings level out of the capture area never
  /// gets a feasible plan again, since every knot must lie inside the geofence.
  Eigen::Vector2d return_center = Eigen::Vector2d::Zero();  ///< [m]
  Eigen::Vector2d return_half_extent = Eigen::Vector2d::Constant(1e9);  ///< [m]
  double fallback_heading_error_limit = 1.0;  ///< [rad]
  /// The turn back starts when the point this far ahead at the current ground velocity leaves the
  /// rectangle, not the plane itself: at 4 m/s a plane needs about a metre to turn away from the
  /// fence, and a plan that runs out near its edge leaves the fallback heading for it. [s]
  double fallback_return_lookahead = 0.5;
  /// Goal deconfliction: when a peer's plan passes within goal_clearance of the goal around the
  /// plan's end (t0 + horizon +- goal_clearance_window), the goal moves sideways or vertically to
  /// the first candidate offset that clears it (or the one that clears most). A goal inside a
  /// peer's separation bound makes the terminal box and the collision rows contradict each other.
  double goal_clearance = 1.0;          ///< [m]; 0 disables
  double goal_clearance_window = 0.4;   ///< [s]
  double goal_lateral_step = 0.5;       ///< sideways candidate offsets, multiples of this [m]
  double goal_vertical_step = 0.3;      ///< vertical candidate offsets [m]
  /// Goals are kept inside this box (W frame), e.g. the geofence less a margin [m].
  Eigen::Vector3d goal_min = Eigen::Vector3d::Constant(-1e3);
  Eigen::Vector3d goal_max = Eigen::Vector3d::Constant(1e3);
  /// Throws std::invalid_argument naming the field if inconsistent.
  void validate() const;
};

/// Counters of one controller's life.
struct ControllerStats {
  std::uint64_t cycles = 0;
  std::uint64_t requests = 0;           ///< problems posed
  std::uint64_t accepted = 0;           ///< usable plans switched to
  std::uint64_t failed = 0;             ///< unusable results
  std::uint64_t late = 0;               ///< results missing at the switch time
  std::uint64_t fallback_cycles = 0;    ///< cycles flown on the fallback law
  std::uint64_t saturated_cycles = 0;   ///< cycles with any input clipped to its limits
  std::uint64_t non_finite_inputs = 0;  ///< policy outputs replaced because not finite
  std::uint64_t goals_moved = 0;        ///< goals moved off a peer's plan
  std::uint64_t blind_cycles = 0;       ///< failsafe() calls: no state
  std::uint64_t coast_cycles = 0;       ///< of which the plan flew on, dead-reckoned
  std::uint64_t plans_dropped = 0;      ///< plans dropped after failsafe_coast without a state
  std::uint64_t resumes = 0;            ///< states back after that: problems posed at once
  std::uint64_t plans_resumed = 0;      ///< of which found the plane in the dropped plan's tube
  std::uint64_t answers_dropped = 0;    ///< results for a problem posed before the plan was dropped
  double activation_time = -1.0;        ///< [s], < 0 while passive
};

/// What one control cycle produced.
struct ControlOutput {
  ActuatorCommand command;                   ///< deflections at the end of the cycle, throttle
  InputVector u = InputVector::Zero();       ///< applied (saturated) input: surface rates, throttle
  StateVector x_estimate = StateVector::Zero();  ///< measured rigid body + own actuator states
  bool tracking = false;                     ///< a plan is being tracked (p_desired is valid)
  Eigen::Vector3d p_desired = Eigen::Vector3d::Zero();  ///< plan position now [m]
  bool planning_due = false;                 ///< a new problem is posed: planning_problem()
  bool switched = false;                     ///< a new plan took over this cycle
  /// The first cycle with a state after failsafe() dropped the plan (a problem is posed).
  bool resumed = false;
  /// What is flown is worth sharing now: failsafe() has just dropped the plan (the glide's
  /// prediction, fallback_shared_plan()), or the state is back after that (the dropped plan
  /// flown again, current_shared_plan(), or the fallback's prediction).
  bool share_flight = false;
  /// failsafe() flew this cycle on the dead-reckoned state (x_estimate), not the glide.
  bool coasting = false;
};

class RecedingHorizonController {
 public:
  /// @throws std::invalid_argument for inconsistent settings or if trim at cruise speed fails.
  RecedingHorizonController(const FlightModel& model, AgentId id, RecedingHorizonSettings settings,
                            std::unique_ptr<ReferencePattern> reference);
  RecedingHorizonController(const RecedingHorizonController&) = delete;
  RecedingHorizonController& operator=(const RecedingHorizonController&) = delete;

  /// One control cycle at swarm time t [s] from the latest measurement (must be valid).
  /// Call every control_period. Never throws; the command is finite and within limits.
  ControlOutput update(double t, const MeasuredState& measured);

  /// One control cycle at swarm time t [s] without a usable state: the coast, then the failsafe
  /// glide (see the top). Passive and disarmed before activation. Never throws.
  ControlOutput failsafe(double t);
  /// Flying failsafe() cycles, no valid state since.
  bool blind() const { return blind_; }
  /// ... for longer than failsafe_coast: the plan is dropped, the glide is shared.
  bool lost() const { return lost_; }

  /// The problem posed by the last cycle that returned planning_due (null if none is pending).
  /// Its pointers (obstacles, initial guess) stay valid until the next update().
  const PlanningProblem* planning_problem() const;

  /// Hands back the result for the pending problem. Returns the plan to share with peers when
  /// the result is usable (it takes over at the problem's t0). A usable result's warm start is
  /// kept and passed with the next problem that shifts this plan by one interval. `posed_t0`, the
  /// t0 of the problem answered (NaN: the pending one): a result for another problem is dropped
  /// (answers_dropped) and the pending problem stays pending; after failsafe() dropped the plan
  /// every result is dropped until the state is back.
  std::optional<SharedPlan> accept(const PlanResult& result, double now,
                                   double posed_t0 = std::numeric_limits<double>::quiet_NaN());

  /// The plan being flown, to share again (same sequence number) when the pending solve failed:
  /// a peer that missed it would otherwise plan against an older one for as long as solves keep
  /// failing. std::nullopt when no plan is being tracked at `now`.
  std::optional<SharedPlan> current_shared_plan(double now) const;

  /// While the fallback flies (no plan left) or the failsafe glides: its own prediction, that law
  /// flown on the nominal model from the last estimate (dead-reckoned while blind) over one
  /// horizon (knots every horizon/10 in whole control cycles), shared like a plan under a new
  /// sequence number, so that peers avoid where it is going instead of extrapolating its last
  /// plan or forgetting it. std::nullopt when neither flies.
  std::optional<SharedPlan> fallback_shared_plan(double now);

  /// A peer's plan, as received. Returns what the obstacle map did with it.
  PlanRejection receive(const SharedPlan& plan);

  CommandMode mode() const { return mode_; }
  const ControllerStats& stats() const { return stats_; }
  const TvlqrPolicy& policy() const { return policy_; }
  const TrajectoryObstacleMap& obstacles() const { return obstacles_; }
  /// The tube radius this plane promises now, measured (OnlineTube) [m].
  double tube_radius() const { return std::max(tube_.radius(), tube_next_.radius() - settings_.tube_epsilon); }
  const OnlineTube& tube() const { return tube_; }
  /// The second window's tube (against rho + epsilon) [m].
  const OnlineTube& tube_next() const { return tube_next_; }
  const StateVector& actuators() const { return actuators_; }
  const StateVector& trim_state() const { return trim_x_; }
  const InputVector& trim_input() const { return trim_u_; }
  /// The failsafe's wings-level glide trim at cruise speed (its deflections are commanded).
  const StateVector& glide_state() const { return glide_x_; }
  const GainMatrix& fallback_gain() const { return fallback_k_; }
  AgentId id() const { return id_; }
  const RecedingHorizonSettings& settings() const { return settings_; }

 private:
  enum class Law { kPassive, kTrack, kFallback, kGlide };
  InputVector law_input(Law law, double t, const StateVector& x) const;
  InputVector saturate(const InputVector& u, const StateVector& actuators, bool* clipped) const;
  void integrate_actuators(const InputVector& u, StateVector* actuators) const;
  StateVector predict(Law law, double t, const StateVector& x, double duration) const;
  /// Flies the closed loop (law, saturated inputs, RK4 on the nominal model) from *x at t for
  /// `duration`, in control cycles; false (and *x unspecified) if the state became non-finite.
  bool fly_closed_loop(Law law, double t, double duration, StateVector* x) const;
  /// `law` (the fallback or the glide) flown from x at swarm time t_law over about one horizon, as
  /// a trajectory of 10 knots of whole control cycles starting at t_start; nullopt if it became
  /// non-finite.
  std::optional<HermiteTrajectory> law_flight(Law law, double t_law, double t_start,
                                              StateVector x) const;
  /// Poses the problem for t0 (> t) from x at t, predicted over [t, t0] under `law`.
  void pose_problem(Law law, double t, const StateVector& x, double t0);
  /// The state is back after failsafe(): forget the blind flight's samples and pose at once.
  void resume(double t, const StateVector& x, ControlOutput* out);
  /// One cycle from the estimate x (measured, or dead-reckoned in the coast).
  ControlOutput step(double t, const StateVector& x, bool resuming);
  /// The command of a cycle from its saturated input (integrates the actuator states).
  void finish_cycle(double t, const InputVector& u, ControlOutput* out);
  StateVector deconflict(const StateVector& goal, double t_end);
  Law current_law(double t) const;

  const FlightModel& model_;
  AgentId id_;
  RecedingHorizonSettings settings_;
  std::unique_ptr<ReferencePattern> reference_;
  TrajectoryObstacleMap obstacles_;
  StateVector trim_x_;
  InputVector trim_u_;
  StateVector glide_x_;
  GainMatrix fallback_k_;
  StateVector actuators_;  // deflections and thrust the controller believes (other entries unused)

  CommandMode mode_ = CommandMode::kPassive;
  bool active_ = false;
  double next_switch_ = 0.0;  // [s]
  TvlqrPolicy policy_;
  ControllerStats stats_;

  // The pending request and its answer.
  bool pending_ = false;
  PlanningProblem problem_;
  HermiteTrajectory guess_;
  WarmStart warm_;  // what the solve of the last usable result left
  std::optional<HermiteTrajectory> answer_;
  bool last_solve_usable_ = false;
  std::uint32_t sequence_ = 0;
  std::uint32_t answer_sequence_ = 0;  // shared sequence number of answer_
  std::uint32_t policy_sequence_ = 0;  // ... and of the plan being tracked
  // The tube: the largest deviation from the plan tracked over its first interval.
  OnlineTube tube_;
  double sample_until_ = -1.0;    // the open sample's interval ends then [s]
  double sample_deviation_ = -1.0;  // its largest deviation so far; < 0: none open [m]
  // The second window: the largest deviation from the plan superseded at the last switch, over
  // the interval after it.
  OnlineTube tube_next_;
  std::optional<HermiteTrajectory> superseded_;
  std::optional<TvlqrPolicy> dropped_;  // the plan failsafe() dropped, while lost
  double next_until_ = -1.0;        // [s]
  double next_deviation_ = -1.0;    // < 0: none open [m]
  StateVector last_estimate_ = StateVector::Zero();  // x of the last cycle (dead-reckoned blind)
  double last_update_time_ = -1.0;                    // [s]
  InputVector last_u_ = InputVector::Zero();          // applied over the last cycle
  bool blind_ = false;                                // failsafe() since the last valid state
  bool lost_ = false;                                 // ... past failsafe_coast: plan dropped
  double blind_since_ = 0.0;                          // [s]
};

}  // namespace wingswarm::core
