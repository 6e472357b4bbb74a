#include "wingswarm/core/receding_horizon_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::core {
namespace {

constexpr double kTimeEps = 1e-9;  // [s] slack when comparing cycle times to switch times

}  // namespace

void RecedingHorizonSettings::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("receding-horizon settings: " + what);
  };
  if (!(control_period > 0.0)) fail("control_period must be > 0");
  if (!(replan_interval >= control_period)) fail("replan_interval must be >= control_period");
  const double ratio = replan_interval / control_period;
  if (std::abs(ratio - std::round(ratio)) > 1e-6) {
    fail("replan_interval must be a whole number of control periods");
  }
  if (!(prediction_step > 0.0) || prediction_step > control_period) {
    fail("prediction_step must be in (0, control_period]");
  }
  if (!(tube_radius >= 0.0)) fail("tube_radius must be >= 0");
  if (!(tube_epsilon >= 0.0)) fail("tube_epsilon must be >= 0");
  if (!(failsafe_coast >= 0.0)) fail("failsafe_coast must be >= 0");
  if (!(cruise_speed > 0.0)) fail("cruise_speed must be > 0");
  if (!(horizon > 0.0)) fail("horizon must be > 0");
  if (!(safe_z_max > safe_z_min)) fail("need safe_z_min < safe_z_max");
  if (std::isinf(replan_phase)) fail("replan_phase must be finite or NaN");
  if (std::isinf(fallback_altitude)) fail("fallback_altitude must be finite or NaN");
  if (!(fallback_altitude_error_limit > 0.0)) fail("fallback_altitude_error_limit must be > 0");
  if (!(fallback_heading_error_limit > 0.0)) fail("fallback_heading_error_limit must be > 0");
  if (!(fallback_return_lookahead >= 0.0)) fail("fallback_return_lookahead must be >= 0");
  if (!return_center.allFinite() || (return_half_extent.array() < 0.0).any()) {
    fail("return_center must be finite and return_half_extent >= 0");
  }
  if (!activation_normal.allFinite()) fail("activation_normal must be finite");
  if (!(goal_clearance >= 0.0) || !(goal_clearance_window >= 0.0) ||
      !(goal_lateral_step >= 0.0) || !(goal_vertical_step >= 0.0)) {
    fail("goal_clearance, goal_clearance_window and the goal steps must be >= 0");
  }
  if ((goal_min.array() > goal_max.array()).any()) fail("goal_min must not exceed goal_max");
  weights.validate();
}

RecedingHorizonController::RecedingHorizonController(const FlightModel& model, AgentId id,
                                                     RecedingHorizonSettings settings,
                                                     std::unique_ptr<ReferencePattern> reference)
    : model_(model),
      id_(id),
      settings_(std::move(settings)),
      reference_(std::move(reference)),
      obstacles_(id),
      tube_([&] {
        OnlineTubeSettings t = settings_.tube;  // settings_ is made before tube_
        t.min_radius = settings_.tube_radius;
        t.max_radius = std::max(t.max_radius, t.min_radius);
        return t;
      }()),
      tube_next_([&] {
        OnlineTubeSettings t = settings_.tube;
        t.min_radius = settings_.tube_radius + settings_.tube_epsilon;
        t.max_radius = std::max(t.max_radius, settings_.tube_radius) + settings_.tube_epsilon;
        return t;
      }()) {
  settings_.validate();
  obstacles_.set_tubes(settings_.tube_radius, tube_radius());
  if (!reference_) throw std::invalid_argument("receding-horizon controller: no reference");
  const TrimResult trim = trim_level_flight(model_, settings_.cruise_speed);
  if (!trim.converged) {
    throw std::invalid_argument("receding-horizon controller: no level trim at cruise_speed: " +
                                trim.message);
  }
  trim_x_ = trim.x;
  trim_u_ = trim.u;
  actuators_ = trim_x_;
  const TrimResult glide = trim_glide(model_, settings_.cruise_speed);
  if (!glide.converged) {
    throw std::invalid_argument("receding-horizon controller: no glide trim at cruise_speed: " +
                                glide.message);
  }
  glide_x_ = glide.x;

  // Fallback: infinite-horizon LQR about level trim (Riccati iterated to its fixed point). x and y
  // get no weight: the fallback holds no track, and with a moving reference they are integrators
  // the gain cannot regulate (their weight would make S grow without bound). Yaw keeps its weight
  // and the reference yaw is the current one (wings level) or a turn toward the return centre.
  StateVector xdot;
  StateMatrix ac, ad;
  InputMatrix bc, bd;
  model_.linearize(trim_x_, trim_u_, &xdot, &ac, &bc);
  discretize_zoh(ac, bc, settings_.control_period, &ad, &bd);
  StateVector q = settings_.weights.q;
  q(ix::kPx) = q(ix::kPy) = 0.0;
  const StateMatrix qm = q.asDiagonal().toDenseMatrix();
  const Eigen::Matrix<double, kNu, kNu> rm = settings_.weights.r.asDiagonal().toDenseMatrix();
  StateMatrix s = qm;
  for (int it = 0; it < 20000; ++it) {
    const RiccatiSolution step = solve_discrete_riccati({ad}, {bd}, qm, rm, s);
    const double change = (step.s[0] - s).norm() / std::max(1.0, s.norm());
    s = step.s[0];
    fallback_k_ = step.k[0];
    if (change < 1e-12) break;
  }
  if (!fallback_k_.allFinite()) {
    throw std::invalid_argument("receding-horizon controller: fallback LQR did not converge");
  }
}

RecedingHorizonController::Law RecedingHorizonController::current_law(double t) const {
  if (!active_) return Law::kPassive;
  if (lost_) return Law::kGlide;
  if (!policy_.empty() && t <= policy_.end_time() + kTimeEps) return Law::kTrack;
  return Law::kFallback;
}

InputVector RecedingHorizonController::law_input(Law law, double t, const StateVector& x) const {
  switch (law) {
    case Law::kPassive: {
      InputVector u = InputVector::Zero();  // hold the deflections
      u(iu::kThrottle) = trim_u_(iu::kThrottle);
      return u;
    }
    case Law::kTrack:
      return policy_.control(t, x);
    case Law::kGlide: {  // open loop: surfaces to the glide trim's deflections, throttle off
      InputVector u = InputVector::Zero();
      for (int i = 0; i < 3; ++i) {
        u(i) = (glide_x_(ix::kAileron + i) - x(ix::kAileron + i)) / settings_.control_period;
      }
      return u;  // saturate() clamps the rates
    }
    case Law::kFallback: {
      StateVector xr = trim_x_;
      xr(ix::kPx) = x(ix::kPx);
      xr(ix::kPy) = x(ix::kPy);
      xr(ix::kYaw) = x(ix::kYaw);
      const Eigen::Vector2d to_center = settings_.return_center - x.segment<2>(ix::kPx);
      const Eigen::Vector2d ahead =
          x.segment<2>(ix::kPx) + settings_.fallback_return_lookahead *
                                      (rotation_matrix(x.segment<3>(ix::kRoll)) *
                                       x.segment<3>(ix::kVx)).head<2>();
      const auto outside = [&](const Eigen::Vector2d& p) {
        return ((settings_.return_center - p).cwiseAbs().array() >
                settings_.return_half_extent.array()).any();
      };
      if (outside(x.segment<2>(ix::kPx)) || outside(ahead)) {
        const double err = std::remainder(std::atan2(to_center.y(), to_center.x()) - x(ix::kYaw),
                                          2.0 * std::numbers::pi);
        const double lim = settings_.fallback_heading_error_limit;
        xr(ix::kYaw) = x(ix::kYaw) + std::clamp(err, -lim, lim);
      }
      const double z = x(ix::kPz);
      const double z_hold = std::isnan(settings_.fallback_altitude) ? z : settings_.fallback_altitude;
      const double z_target = std::clamp(z_hold, settings_.safe_z_min, settings_.safe_z_max);
      const double lim = settings_.fallback_altitude_error_limit;
      xr(ix::kPz) = z + std::clamp(z_target - z, -lim, lim);
      return trim_u_ - fallback_k_ * tracking_error(x, xr);
    }
  }
  return trim_u_;
}

InputVector RecedingHorizonController::saturate(const InputVector& u, const StateVector& x,
                                                bool* clipped) const {
  const AircraftParameters& p = model_.parameters();
  const double dt = settings_.control_period;
  const double rl = p.surface_rate_limit, dl = p.deflection_limit;
  InputVector out = u;
  for (int i = 0; i < 3; ++i) {
    const double delta = x(ix::kAileron + i);
    // The rate must also keep the deflection inside its limit at the end of the cycle.
    const double lo = std::clamp((-dl - delta) / dt, -rl, rl);
    const double hi = std::clamp((dl - delta) / dt, -rl, rl);
    out(i) = std::clamp(u(i), std::min(lo, hi), std::max(lo, hi));
  }
  out(iu::kThrottle) = std::clamp(u(iu::kThrottle), 0.0, 1.0);
  *clipped = (out - u).cwiseAbs().maxCoeff() > 1e-12;
  return out;
}

void RecedingHorizonController::integrate_actuators(const InputVector& u,
                                                    StateVector* actuators) const {
  const double dt = settings_.control_period;
  for (int i = 0; i < 3; ++i) (*actuators)(ix::kAileron + i) += u(i) * dt;
  // d(delta_t)/dt = a delta_t + b u_t, exact over the cycle with u_t held.
  const double a = model_.parameters().thrust_a, b = model_.parameters().thrust_b;
  const double e = std::exp(a * dt);
  (*actuators)(ix::kThrust) = e * (*actuators)(ix::kThrust) + b / a * (e - 1.0) * u(iu::kThrottle);
}

bool RecedingHorizonController::fly_closed_loop(Law law, double t, double duration,
                                                StateVector* x) const {
  const int cycles = static_cast<int>(std::lround(duration / settings_.control_period));
  for (int j = 0; j < cycles; ++j) {
    const double tau = t + settings_.control_period * j;
    const Law l = law == Law::kPassive || law == Law::kGlide ? law : current_law(tau);
    InputVector u = law_input(l, tau, *x);
    if (!u.allFinite()) u = trim_u_;
    bool clipped = false;
    u = saturate(u, *x, &clipped);
    *x = rk4_integrate(model_, *x, u, settings_.control_period, settings_.prediction_step);
    if (!x->allFinite()) return false;
  }
  return true;
}

StateVector RecedingHorizonController::predict(Law law, double t, const StateVector& x,
                                               double duration) const {
  StateVector xs = x;
  // Keep the problem finite; the solve will start from x.
  return fly_closed_loop(law, t, duration, &xs) ? xs : x;
}

void RecedingHorizonController::pose_problem(Law law, double t, const StateVector& x,
                                             double t0) {
  const double big_t = settings_.replan_interval;
  const StateVector x_hat = predict(law, t, x, t0 - t);
  problem_ = PlanningProblem{};
  problem_.t0 = t0;
  problem_.x_start = x_hat;
  obstacles_.prune(t);
  problem_.x_goal = deconflict(reference_->goal(t0, x_hat), t0 + settings_.horizon);
  problem_.x_ref = problem_.x_goal;
  problem_.u_ref = trim_u_;
  problem_.h_guess = settings_.horizon / 10.0;  // N = 10 knots intervals, the reference's
  problem_.obstacles = &obstacles_;
  if (!policy_.empty() && policy_.end_time() > t0 + kTimeEps) {
    const double shift = t0 - policy_.start_time();
    guess_ = policy_.plan().shifted(shift);
    problem_.initial_guess = &guess_;
    if (last_solve_usable_ && warm_.valid && std::abs(shift - big_t) < 1e-6) {
      problem_.warm_start = &warm_;
    }
    problem_.multiplier_shift = shift;
  }
  pending_ = true;
  ++stats_.requests;
}

StateVector RecedingHorizonController::deconflict(const StateVector& goal, double t_end) {
  const Eigen::Vector3d p0 = goal.segment<3>(ix::kPx);
  auto clamp = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(p.cwiseMax(settings_.goal_min).cwiseMin(settings_.goal_max));
  };
  // Worst clearance to any peer's plan over the window around the plan's expected end.
  auto clearance = [&](const Eigen::Vector3d& p) {
    double c = std::numeric_limits<double>::infinity();
    const double w = settings_.goal_clearance_window;
    for (int j = -2; j <= 2; ++j) c = std::min(c, obstacles_.clearance(p, t_end + 0.5 * w * j));
    return c;
  };
  StateVector out = goal;
  out.segment<3>(ix::kPx) = clamp(p0);
  if (settings_.goal_clearance <= 0.0 || obstacles_.peers().empty()) return out;
  double best = clearance(out.segment<3>(ix::kPx));
  if (best >= settings_.goal_clearance) return out;
  const double yaw = goal(ix::kYaw);
  const Eigen::Vector3d left(-std::sin(yaw), std::cos(yaw), 0.0);
  const double a = settings_.goal_lateral_step, v = settings_.goal_vertical_step;
  const Eigen::Vector3d offsets[] = {a * left,         -a * left,          2 * a * left,
                                     -2 * a * left,    v * Eigen::Vector3d::UnitZ(),
                                     -v * Eigen::Vector3d::UnitZ(), 3 * a * left, -3 * a * left};
  Eigen::Vector3d chosen = out.segment<3>(ix::kPx);
  for (const Eigen::Vector3d& d : offsets) {
    const Eigen::Vector3d p = clamp(p0 + d);
    const double c = clearance(p);
    if (c > best + 1e-9) {
      best = c;
      chosen = p;
    }
    if (c >= settings_.goal_clearance) break;
  }
  if ((chosen - out.segment<3>(ix::kPx)).norm() > 0.0) ++stats_.goals_moved;
  out.segment<3>(ix::kPx) = chosen;
  return out;
}

ControlOutput RecedingHorizonController::update(double t, const MeasuredState& measured) {
  StateVector x = to_state_vector(measured, actuators_);
  if (blind_ && (!measured.valid() || !x.allFinite())) return failsafe(t);
  if (lost_) x(ix::kYaw) = unwrap_angle(x(ix::kYaw), last_estimate_(ix::kYaw));
  if (!measured.valid() || !x.allFinite()) {
    // A measurement without velocities (a first frame, after a gap shorter than the agent's state
    // timeout): hold the plan's own state (the feedback term vanishes) or the trim. A longer gap
    // is failsafe()'s, which dead-reckons.
    x = policy_.empty() ? trim_x_ : policy_.plan().state(t);
    x.segment<4>(ix::kAileron) = actuators_.segment<4>(ix::kAileron);
  }
  // Mocap yaw lives in (-pi, pi]; plans carry a continuous yaw. Unwrap next to the plan so that
  // the predicted start, the warm start and the goal agree on the turn count.
  if (!policy_.empty()) {
    const double plan_yaw = policy_.plan().state(t)(ix::kYaw);
    x(ix::kYaw) = unwrap_angle(x(ix::kYaw), plan_yaw);
  }
  const bool resuming = lost_ && active_;
  blind_ = false;
  lost_ = false;
  return step(t, x, resuming);
}

ControlOutput RecedingHorizonController::step(double t, const StateVector& x, bool resuming) {
  ++stats_.cycles;
  ControlOutput out;
  out.x_estimate = x;
  last_estimate_ = x;
  last_update_time_ = t;

  if (!active_ && settings_.activation_normal.dot(x.segment<3>(ix::kPx)) >=
                      settings_.activation_offset) {
    active_ = true;
    stats_.activation_time = t;
    next_switch_ = t;
    if (!std::isnan(settings_.replan_phase)) {
      const double big_t = settings_.replan_interval;
      next_switch_ = settings_.replan_phase +
                     big_t * std::ceil((t - settings_.replan_phase) / big_t - 1e-6);
    }
  }
  if (resuming) {
    resume(t, x, &out);
  } else if (active_ && t >= next_switch_ - kTimeEps) {
    if (pending_) {  // no answer arrived for this switch time
      ++stats_.late;
      pending_ = false;
      last_solve_usable_ = false;
    }
    if (answer_) {
      try {
        std::optional<HermiteTrajectory> superseded;
        if (current_law(t) == Law::kTrack) superseded = policy_.plan();
        policy_ = TvlqrPolicy::design(model_, *answer_, settings_.weights,
                                      settings_.control_period);
        policy_sequence_ = answer_sequence_;
        ++stats_.accepted;
        out.switched = true;
        if (next_deviation_ >= 0.0) tube_next_.add(next_deviation_);
        superseded_ = std::move(superseded);
        next_deviation_ = superseded_ ? 0.0 : -1.0;
        next_until_ = superseded_ ? std::min(t + settings_.replan_interval, superseded_->end_time())
                                  : -1.0;
      } catch (const std::exception&) {
        ++stats_.failed;
        last_solve_usable_ = false;
      }
      answer_.reset();
    }
    pose_problem(current_law(t), t, x, t + settings_.replan_interval);
    out.planning_due = true;
    while (next_switch_ <= t + kTimeEps) next_switch_ += settings_.replan_interval;
  }

  const Law law = current_law(t);
  InputVector u = law_input(law, t, x);
  if (!u.allFinite()) {
    ++stats_.non_finite_inputs;
    u = law_input(Law::kFallback, t, x);
    if (!u.allFinite()) u = trim_u_;
  }
  bool clipped = false;
  u = saturate(u, actuators_, &clipped);
  if (clipped) ++stats_.saturated_cycles;
  mode_ = law == Law::kPassive  ? CommandMode::kPassive
          : law == Law::kTrack ? CommandMode::kTracking
                               : CommandMode::kFallback;
  if (law == Law::kFallback && stats_.accepted > 0) ++stats_.fallback_cycles;
  if (out.switched) {  // the plan flown until now has had its interval: one sample
    if (sample_deviation_ >= 0.0) tube_.add(sample_deviation_);
    sample_deviation_ = law == Law::kTrack ? 0.0 : -1.0;
    sample_until_ = t + settings_.replan_interval;
    obstacles_.set_tubes(settings_.tube_radius, tube_radius());
  }
  if (next_deviation_ >= 0.0 && t <= next_until_ + kTimeEps) {
    next_deviation_ = std::max(next_deviation_,
                               (x.segment<3>(ix::kPx) - superseded_->state(t).segment<3>(ix::kPx)).norm());
  }
  if (law == Law::kTrack) {
    out.tracking = true;
    out.p_desired = policy_.plan().state(t).segment<3>(ix::kPx);
    if (sample_deviation_ >= 0.0 && t <= sample_until_ + kTimeEps) {
      sample_deviation_ =
          std::max(sample_deviation_, (x.segment<3>(ix::kPx) - out.p_desired).norm());
    }
  }
  finish_cycle(t, u, &out);
  return out;
}

void RecedingHorizonController::finish_cycle(double t, const InputVector& u, ControlOutput* out) {
  integrate_actuators(u, &actuators_);
  last_u_ = u;
  out->u = u;
  out->command.agent_id = id_;
  out->command.stamp = t;
  out->command.aileron = actuators_(ix::kAileron);
  out->command.elevator = actuators_(ix::kElevator);
  out->command.rudder = actuators_(ix::kRudder);
  out->command.throttle = u(iu::kThrottle);
  out->command.armed = active_;
  out->command.mode = mode_;
}

ControlOutput RecedingHorizonController::failsafe(double t) {
  ++stats_.blind_cycles;
  if (!blind_) {
    blind_ = true;
    blind_since_ = t;
  }
  StateVector x = last_update_time_ >= 0.0 ? last_estimate_ : trim_x_;
  const double cycle = settings_.control_period;
  if (active_ && last_update_time_ >= 0.0 && t > last_update_time_ + kTimeEps) {
    // Dead reckoning: the last cycle's input over its cycle, then the law of the moment over any
    // cycles the caller skipped.
    StateVector next = rk4_integrate(model_, x, last_u_, cycle, settings_.prediction_step);
    bool finite = next.allFinite();
    const double rest = t - last_update_time_ - cycle;
    if (finite && rest > 0.5 * cycle) {
      finite = fly_closed_loop(Law::kFallback, last_update_time_ + cycle, rest, &next);
    }
    if (finite) x = next;
  }
  x.segment<4>(ix::kAileron) = actuators_.segment<4>(ix::kAileron);
  if (active_ && !lost_ && t < blind_since_ + settings_.failsafe_coast - kTimeEps) {
    // The coast: the plan (or the fallback) flown on from the dead-reckoned state, as peers
    // expect. Intervals flown blind give the tubes no sample.
    ++stats_.coast_cycles;
    ControlOutput out = step(t, x, false);
    sample_deviation_ = -1.0;
    next_deviation_ = -1.0;
    out.coasting = true;
    return out;
  }
  ++stats_.cycles;
  bool dropped = false;
  if (!lost_) {
    dropped = active_;
    // The plan and any answer were made for a state no longer known: a plane that flew neither
    // must not go back to them. A pending answer is dropped when it arrives (accept()).
    lost_ = true;
    if (active_) ++stats_.plans_dropped;
    dropped_ = policy_.empty() ? std::nullopt : std::optional<TvlqrPolicy>(std::move(policy_));
    policy_ = TvlqrPolicy{};
    answer_.reset();
    superseded_.reset();
    sample_deviation_ = -1.0;
    next_deviation_ = -1.0;
  }
  ControlOutput out;
  last_estimate_ = x;
  last_update_time_ = t;
  out.x_estimate = x;
  bool clipped = false;
  const InputVector u = saturate(law_input(Law::kGlide, t, x), actuators_, &clipped);
  mode_ = active_ ? CommandMode::kFailsafe : CommandMode::kPassive;
  finish_cycle(t, u, &out);
  out.share_flight = dropped;
  return out;
}

void RecedingHorizonController::resume(double t, const StateVector& x, ControlOutput* out) {
  ++stats_.resumes;
  pending_ = false;  // a problem posed before the state was lost is answered for nothing
  // Back inside the dropped plan's tube: it is flown again (under a new number, newer than the
  // glide peers hold) instead of the fallback until the next plan.
  if (dropped_ && t < dropped_->end_time() - kTimeEps &&
      (x.segment<3>(ix::kPx) - dropped_->plan().state(t).segment<3>(ix::kPx)).norm() <=
          tube_radius()) {
    policy_ = std::move(*dropped_);
    policy_sequence_ = ++sequence_;
    ++stats_.plans_resumed;
  }
  dropped_.reset();
  // The first switch time at least T ahead, on the phase's grid when there is one.
  const double big_t = settings_.replan_interval;
  double t0 = t + big_t;
  if (!std::isnan(settings_.replan_phase)) {
    t0 = settings_.replan_phase + big_t * std::ceil((t0 - settings_.replan_phase) / big_t - 1e-6);
  }
  pose_problem(current_law(t), t, x, t0);
  next_switch_ = t0;
  out->planning_due = true;
  out->resumed = true;
  out->share_flight = true;
}

const PlanningProblem* RecedingHorizonController::planning_problem() const {
  return pending_ ? &problem_ : nullptr;
}

std::optional<SharedPlan> RecedingHorizonController::accept(const PlanResult& result, double now,
                                                           double posed_t0) {
  if (!pending_) return std::nullopt;  // late: the switch time has passed (counted there)
  if (lost_ || (!std::isnan(posed_t0) && std::abs(posed_t0 - problem_.t0) > 1e-6)) {
    ++stats_.answers_dropped;  // posed for a state no longer known
    if (lost_) pending_ = false;
    return std::nullopt;
  }
  pending_ = false;
  if (result.usable() && result.warm_start.valid) warm_ = result.warm_start;
  if (!result.usable() || result.plan.empty() ||
      std::abs(result.plan.start_time() - problem_.t0) > 1e-6) {
    ++stats_.failed;
    last_solve_usable_ = false;
    return std::nullopt;
  }
  answer_ = result.plan;
  last_solve_usable_ = true;
  answer_sequence_ = ++sequence_;
  return result.plan.to_shared_plan(id_, answer_sequence_, now, tube_radius());
}

std::optional<SharedPlan> RecedingHorizonController::current_shared_plan(double now) const {
  if (policy_.empty() || policy_sequence_ == 0 || policy_.end_time() <= now) return std::nullopt;
  return policy_.plan().to_shared_plan(id_, policy_sequence_, now, tube_radius());
}

std::optional<HermiteTrajectory> RecedingHorizonController::law_flight(Law law, double t_law,
                                                                      double t_start,
                                                                      StateVector x) const {
  // Ten knots over about one horizon, each a whole number of control cycles (the fallback's
  // commands are held over a cycle, as in flight).
  const int n = 10;
  const double cycle = settings_.control_period;
  const double h = cycle * std::max(1.0, std::round(settings_.horizon / n / cycle));
  std::vector<StateVector> xs, xdots;
  std::vector<InputVector> us;
  for (int k = 0; k <= n; ++k) {
    bool clipped = false;
    InputVector u = law_input(law, t_law + k * h, x);
    if (!u.allFinite()) u = trim_u_;
    u = saturate(u, x, &clipped);
    xs.push_back(x);
    us.push_back(u);
    xdots.push_back(model_.f(x, u));
    if (k < n && !fly_closed_loop(law, t_law + k * h, h, &x)) return std::nullopt;
  }
  return HermiteTrajectory(t_start, h, std::move(xs), std::move(us), std::move(xdots));
}

std::optional<SharedPlan> RecedingHorizonController::fallback_shared_plan(double now) {
  const Law law = current_law(now);
  if (last_update_time_ < 0.0 || (law != Law::kFallback && !lost_)) return std::nullopt;
  const std::optional<HermiteTrajectory> predicted =
      law_flight(law, now, last_update_time_, last_estimate_);
  if (!predicted) return std::nullopt;
  return predicted->to_shared_plan(id_, ++sequence_, now, tube_radius());
}

PlanRejection RecedingHorizonController::receive(const SharedPlan& plan) {
  return obstacles_.update(plan);
}

}  // namespace wingswarm::core
