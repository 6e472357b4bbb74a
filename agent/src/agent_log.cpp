#include "wingswarm/agent/agent_log.hpp"

namespace wingswarm::agent {
namespace {
void append(std::vector<double>* row, const core::StateVector& x) {
  for (int i = 0; i < core::kNx; ++i) row->push_back(x(i));
}
}  // namespace

void log_event(RunFolder* run, double t, core::AgentId plane, core::AgentId other, Event e,
               double value) {
  if (run == nullptr || !run->enabled()) return;
  if (!run->has("events")) run->open_csv("events", {"t", "plane", "other", "event", "value"});
  run->row("events", {t, static_cast<double>(plane), static_cast<double>(other),
                      static_cast<double>(static_cast<int>(e)), value});
}

std::vector<std::string> state_columns(const std::string& prefix) {
  return {prefix + "x", prefix + "y", prefix + "z", prefix + "roll", prefix + "pitch",
          prefix + "yaw", prefix + "aileron", prefix + "elevator", prefix + "rudder",
          prefix + "thrust", prefix + "vx_B", prefix + "vy_B", prefix + "vz_B", prefix + "wx_B",
          prefix + "wy_B", prefix + "wz_B"};
}

AgentLog::AgentLog(RunFolder* run) : run_(run) {
  if (run_ == nullptr) return;
  std::vector<std::string> cols = {"t", "plane", "stamp"};
  for (const auto& c : state_columns("")) cols.push_back(c);
  run_->open_csv("estimates", cols);
  run_->open_csv("commands", {"t", "plane", "mode", "armed", "aileron", "elevator", "rudder",
                              "throttle", "u_aileron_rate", "u_elevator_rate", "u_rudder_rate",
                              "tracking", "x_d", "y_d", "z_d", "tracking_error"});
  run_->open_csv("plans", {"t_request", "plane", "t0", "status", "usable", "iterations",
                           "solve_wall_time", "solver_time", "overrun", "cost", "max_defect",
                           "min_clearance_margin", "collision_constraints", "peers_considered",
                           "peers_total", "h", "sequence", "attempts", "attempt",
                           "recovering_peers", "first_status", "iterations_all", "deadline",
                           "tube_radius"});
  cols = {"plane", "sequence", "t0", "k", "t"};
  for (const auto& c : state_columns("")) cols.push_back(c);
  for (const auto& c : {"u_aileron_rate", "u_elevator_rate", "u_rudder_rate", "u_throttle"}) {
    cols.push_back(c);
  }
  run_->open_csv("plan_knots", cols);
}

void AgentLog::cycle(double t, core::AgentId id, double stamp, const core::ControlOutput& out,
                     double tracking_error) {
  if (run_ == nullptr) return;
  core::CommandMode& last = modes_.try_emplace(id, core::CommandMode::kPassive).first->second;
  const core::CommandMode mode = out.command.mode;
  if (mode != last) {
    if (last == core::CommandMode::kPassive) log_event(run_, t, id, 0, Event::kActivation, 0);
    if (mode == core::CommandMode::kFallback) log_event(run_, t, id, 0, Event::kFallback, 0);
    if (mode == core::CommandMode::kFailsafe) log_event(run_, t, id, 0, Event::kFailsafe, 0);
    last = mode;
  }
  std::vector<double> row = {t, static_cast<double>(id), stamp};
  append(&row, out.x_estimate);
  run_->row("estimates", row);
  run_->row("commands", {t, static_cast<double>(id), static_cast<double>(out.command.mode),
                         out.command.armed ? 1.0 : 0.0, out.command.aileron, out.command.elevator,
                         out.command.rudder, out.command.throttle, out.u(0), out.u(1), out.u(2),
                         out.tracking ? 1.0 : 0.0, out.p_desired.x(), out.p_desired.y(),
                         out.p_desired.z(), tracking_error});
}

void AgentLog::plan(double t, core::AgentId id, const PlanOutcome& o, bool overrun,
                    const Publication& pub) {
  if (run_ == nullptr) return;
  const core::PlanResult& r = o.result;
  if (overrun) log_event(run_, t, id, 0, Event::kOverrun, o.wall_time);
  if (!r.usable()) log_event(run_, t, id, 0, Event::kSolveFailed, static_cast<double>(r.status));
  const double seq = pub.fresh ? static_cast<double>(pub.plan->sequence) : 0.0;
  run_->row("plans", {t, static_cast<double>(id), o.t0, static_cast<double>(r.status),
                      r.usable() ? 1.0 : 0.0, static_cast<double>(r.iterations), o.wall_time,
                      r.solve_time, overrun ? 1.0 : 0.0, r.cost, r.max_defect,
                      r.min_clearance_margin, static_cast<double>(r.collision_constraints),
                      static_cast<double>(r.peers_considered), static_cast<double>(r.peers_total),
                      r.plan.empty() ? 0.0 : r.plan.time_step(), seq,
                      static_cast<double>(o.attempts), static_cast<double>(o.taken),
                      static_cast<double>(r.recovering_peers),
                      static_cast<double>(static_cast<int>(o.first_status)),
                      static_cast<double>(o.iterations), o.hit_deadline ? 1.0 : 0.0,
                      pub.plan ? pub.plan->tube_radius : -1.0});  // -1: nothing published
  if (!pub.fresh) return;
  const auto& xs = r.plan.knot_states();
  const auto& us = r.plan.knot_inputs();
  for (std::size_t kk = 0; kk < xs.size(); ++kk) {
    std::vector<double> row = {static_cast<double>(id), seq, r.plan.start_time(),
                               static_cast<double>(kk), r.plan.knot_time(static_cast<int>(kk))};
    append(&row, xs[kk]);
    for (int j = 0; j < core::kNu; ++j) row.push_back(us[kk](j));
    run_->row("plan_knots", row);
  }
}

}  // namespace wingswarm::agent
