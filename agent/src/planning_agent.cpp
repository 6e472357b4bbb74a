#include "wingswarm/agent/planning_agent.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <future>
#include <stdexcept>
#include <utility>

namespace wingswarm::agent {

void PlanningAgentSettings::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("planning agent settings: " + what);
  };
  if (!(retry_separation >= 0.0)) fail("retry_separation must be >= 0 [m]");
  if (!(retry_goal_box >= 0.0)) fail("retry_goal_box must be >= 0 [m]");
  if (warm_stall_iterations < 0) fail("warm_stall_iterations must be >= 0 (0: none)");
  if (!(stall_fraction > 0.0 && stall_fraction <= 1.0)) fail("stall_fraction must be in (0, 1]");
  controller.validate();
  planner.validate();
}

const char* to_string(Attempt a) {
  switch (a) {
    case Attempt::kNone: return "none";
    case Attempt::kWarm: return "warm";
    case Attempt::kRelaxed: return "relaxed";
    case Attempt::kCold: return "cold";
    case Attempt::kFirst: return "first";
  }
  return "?";
}

PlanRequest::PlanRequest(const core::PlanningProblem& problem)
    : problem_(std::make_unique<core::PlanningProblem>(problem)) {
  if (problem.obstacles != nullptr) {
    obstacles_ = std::make_unique<core::TrajectoryObstacleMap>(*problem.obstacles);
    problem_->obstacles = obstacles_.get();
  }
  if (problem.initial_guess != nullptr) {
    guess_ = std::make_unique<core::HermiteTrajectory>(*problem.initial_guess);
    problem_->initial_guess = guess_.get();
  }
  if (problem.warm_start != nullptr) {
    warm_ = std::make_unique<core::WarmStart>(*problem.warm_start);
    problem_->warm_start = warm_.get();
  }
  problem_->cancel = nullptr;
}

PlanningAgent::PlanningAgent(const core::FlightModel& model, core::AgentId id,
                             PlanningAgentSettings settings,
                             std::unique_ptr<core::ReferencePattern> reference, core::Clock clock)
    : settings_((settings.validate(), std::move(settings))),
      clock_(std::move(clock)),
      controller_(model, id, settings_.controller, std::move(reference)),
      optimizer_(std::make_unique<core::TrajectoryOptimizer>(model, settings_.planner, clock_)) {
  if (settings_.retry_separation > 0.0 &&
      settings_.retry_separation <= settings_.planner.separation) {
    core::PlannerSettings relaxed = settings_.planner;
    relaxed.separation = settings_.retry_separation;
    for (int a = 0; a < 3; ++a) {
      relaxed.final_box(core::ix::kPx + a) =
          std::max(relaxed.final_box(core::ix::kPx + a), settings_.retry_goal_box);
    }
    relaxed_optimizer_ = std::make_unique<core::TrajectoryOptimizer>(model, relaxed, clock_);
  }
}

PlanningAgent::~PlanningAgent() = default;

core::ControlOutput PlanningAgent::update(double t, const core::MeasuredState& measured) {
  return controller_.update(t, measured);
}

core::ControlOutput PlanningAgent::failsafe(double t) { return controller_.failsafe(t); }

Publication PlanningAgent::shared_flight(double now) {
  Publication pub;
  if ((pub.plan = controller_.current_shared_plan(now))) return pub;
  if ((pub.plan = controller_.fallback_shared_plan(now))) ++stats_.fallback_plans;
  return pub;
}

std::optional<PlanRequest> PlanningAgent::take_request() const {
  const core::PlanningProblem* p = controller_.planning_problem();
  if (p == nullptr) return std::nullopt;
  return PlanRequest(*p);
}

core::PlanResult PlanningAgent::attempt(core::TrajectoryOptimizer& optimizer,
                                        core::PlanningProblem problem,
                                        const PlanRequest& request, bool* hit_deadline) {
  problem.deadline = request.deadline;
  if (problem.cancel == nullptr) problem.cancel = request.cancel;
  core::PlanResult r;
  try {
    r = optimizer.solve(problem);
  } catch (const std::exception& e) {  // solve() reports by status; a throw is a bug, not a crash
    r = core::PlanResult{};
    r.message = std::string("the attempt threw: ") + e.what();
  }
  if (r.stopped_at_deadline) *hit_deadline = true;
  return r;
}

PlanOutcome PlanningAgent::solve(const PlanRequest& request) {
  const double w0 = clock_ ? clock_() : 0.0;
  const core::PlanningProblem& p = request.problem();
  PlanOutcome o;
  o.t0 = p.t0;
  const bool warm = p.initial_guess != nullptr;
  const bool cold_due = warm && settings_.retry_cold;

  core::PlanningProblem first = p;
  if (warm && (cold_due || relaxed_optimizer_)) {
    first.stall_iterations = settings_.warm_stall_iterations;
    first.stall_fraction = settings_.stall_fraction;
  }
  core::PlanningProblem relaxed = p;
  relaxed.warm_start = nullptr;  // its own multipliers would be another problem's

  // The retry at retry_separation is wanted whenever a warm attempt fails: it may run beside it.
  std::atomic<bool> cancel_relaxed{false};
  bool relaxed_hit = false;
  std::future<core::PlanResult> beside;
  const bool side_by_side = settings_.attempts_side_by_side && warm && relaxed_optimizer_ &&
                            settings_.planner.linear_solver == core::LinearSolver::kStructured;
  if (side_by_side) {
    core::PlanningProblem q = relaxed;
    q.cancel = &cancel_relaxed;
    beside = std::async(std::launch::async, [this, q, &request, &relaxed_hit] {
      return attempt(*relaxed_optimizer_, q, request, &relaxed_hit);
    });
  }

  core::PlanResult r = attempt(*optimizer_, first, request, &o.hit_deadline);
  o.first_status = r.status;
  o.iterations = r.iterations;
  o.attempts = 1;
  if (r.usable()) {
    o.taken = warm ? Attempt::kWarm : Attempt::kFirst;
    if (side_by_side) {
      cancel_relaxed.store(true);
      beside.wait();
    }
  } else {
    std::optional<core::PlanResult> rel;
    if (relaxed_optimizer_) {
      rel = side_by_side ? beside.get() : attempt(*relaxed_optimizer_, relaxed, request, &relaxed_hit);
      o.relaxed_retried = true;
      ++o.attempts;
      o.iterations += rel->iterations;
    }
    if (rel && rel->usable()) {
      r = std::move(*rel);
      // Warm starts come from solves at the planner's own settings only.
      r.warm_start = core::WarmStart{};
      o.taken = Attempt::kRelaxed;
      o.cold_skipped = cold_due;
    } else if (cold_due) {
      core::PlanningProblem cold = p;
      cold.initial_guess = nullptr;
      cold.warm_start = nullptr;
      core::PlanResult c = attempt(*optimizer_, cold, request, &o.hit_deadline);
      o.cold_retried = true;
      ++o.attempts;
      o.iterations += c.iterations;
      if (c.usable()) {
        r = std::move(c);
        o.taken = Attempt::kCold;
      } else {
        r = rel ? std::move(*rel) : std::move(c);
      }
    } else if (rel) {
      r = std::move(*rel);
    }
  }
  o.hit_deadline = o.hit_deadline || relaxed_hit;
  o.result = std::move(r);
  o.wall_time = clock_ ? clock_() - w0 : 0.0;
  return o;
}

Publication PlanningAgent::finish(PlanOutcome&& o, double now) {
  ++stats_.solves;
  stats_.solve_wall_sum += o.wall_time;
  stats_.solve_wall_max = std::max(stats_.solve_wall_max, o.wall_time);
  stats_.iterations_sum += o.iterations;
  if (o.cold_retried) ++stats_.cold_retries;
  if (o.cold_skipped) ++stats_.cold_skipped;
  if (o.relaxed_retried) ++stats_.separation_retries;
  if (o.taken == Attempt::kRelaxed) ++stats_.separation_rescues;
  if (o.hit_deadline) ++stats_.deadline_stops;

  Publication pub;
  pub.plan = controller_.accept(o.result, now, o.t0);
  pub.fresh = pub.plan.has_value();
  if (!pub.plan && settings_.republish_on_failure) {
    pub.plan = controller_.current_shared_plan(now);
    if (pub.plan) {
      ++stats_.republished;
    } else if ((pub.plan = controller_.fallback_shared_plan(now))) {
      ++stats_.fallback_plans;
    }
  }
  return pub;
}

core::PlanRejection PlanningAgent::receive(const core::SharedPlan& plan) {
  ++stats_.plans_received;
  const core::PlanRejection r = controller_.receive(plan);
  if (r != core::PlanRejection::kAccepted) ++stats_.plans_rejected;
  return r;
}

AgentStats PlanningAgent::stats() const {
  AgentStats s = stats_;
  s.controller = controller_.stats();
  return s;
}

}  // namespace wingswarm::agent
