#include "swarm_simulator.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include <time.h>

#include "wingswarm/agent/message_channel.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/dds/conversions.hpp"

namespace wingswarm::sim {
namespace {

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double process_cpu_seconds() {
  timespec t{};
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t) != 0) return 0.0;
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct PendingMessage {
  core::AgentId to = 0;
  core::SharedPlan plan;
};

// What the simulator keeps of each plane beside its agent.
struct PlaneRecord {
  PlaneSummary summary;
  double tracking_error_sum = 0.0;
  double tube_sum = 0.0;  // of the tube radii it published [m]
};

class SwarmSimulation {
 public:
  explicit SwarmSimulation(const SimConfig& config);
  SimResult fly();

 private:
  void deliver(double t);
  void control(int i, double t);
  void share(int i, double t, const agent::Publication& pub);

  const SimConfig& config_;
  double wall_start_, cpu_start_;
  core::FlightModel nominal_;
  RunFolder run_;
  World world_;
  AgentLog log_;
  std::vector<std::unique_ptr<agent::PlanningAgent>> agents_;
  std::vector<PlaneRecord> records_;
  agent::MessageChannel channel_;
  std::multimap<double, PendingMessage> in_flight_;  // by delivery time, FIFO for equal times
};

SwarmSimulation::SwarmSimulation(const SimConfig& config)
    : config_(config),
      wall_start_(wall_seconds()),
      cpu_start_(process_cpu_seconds()),
      nominal_(core::load_aircraft(config.aircraft_file)),
      run_(config.out_dir.empty() ? RunFolder() : RunFolder(config.out_dir)),
      world_(config, nominal_, run_.enabled() ? &run_ : nullptr),
      log_(run_.enabled() ? &run_ : nullptr),
      channel_(config.messages, agent::random_stream(config.seed, 0, agent::Purpose::kMessages)) {
  run_.write_file("config.yaml", to_yaml(config_));
  for (int i = 0; i < config.scenario.planes; ++i) {
    agent::PlaneSetup s = agent::plane_setup(config, nominal_, i);
    agents_.push_back(std::make_unique<agent::PlanningAgent>(
        nominal_, s.id, std::move(s.settings), std::move(s.pattern), wall_seconds));
    PlaneRecord r;
    r.summary.id = s.id;
    records_.push_back(r);
  }
}

SimResult SwarmSimulation::fly() {
  const double dt = world_.step();
  const int control_every =
      static_cast<int>(std::lround(config_.agent.controller.control_period / dt));
  const long steps = std::lround(config_.scenario.duration / dt);
  const double big_t = config_.agent.controller.replan_interval;
  const double period = config_.agent.controller.control_period;
  for (long k = 0; k <= steps; ++k) {
    const double t = dt * static_cast<double>(k);
    deliver(t);                                            // 1. plans due for delivery
    if (k % world_.mocap_every() == 0) world_.measure(t);  // 2. mocap frames
    // 3. Control cycles (from the second mocap frame on).
    const bool control_tick = k % control_every == 0 && k >= world_.mocap_every();
    if (control_tick) {
      for (int i = 0; i < world_.planes(); ++i) control(i, t);
    }
    world_.check(t, control_tick);  // 4. collisions, distances and the geofence
    if (k < steps) world_.integrate();  // 5. the truth over one step
    if (control_tick && std::fmod(t + 1e-9, big_t) < period) run_.flush();
  }

  SimResult result;
  result.duration = config_.scenario.duration;
  result.world = world_.totals();
  for (int i = 0; i < world_.planes(); ++i) {
    PlaneSummary s = records_[static_cast<std::size_t>(i)].summary;
    s.agent = agents_[static_cast<std::size_t>(i)]->stats();
    s.tracking_error_mean =
        s.tracking_samples ? records_[static_cast<std::size_t>(i)].tracking_error_sum / s.tracking_samples : 0.0;
    s.solve_wall_mean = s.agent.solves ? s.agent.solve_wall_sum / s.agent.solves : 0.0;
    s.tube_mean = s.tube_plans ? records_[static_cast<std::size_t>(i)].tube_sum / s.tube_plans : 0.0;
    s.iterations_mean = s.agent.solves ? s.agent.iterations_sum / s.agent.solves : 0.0;
    s.altitude_violations = world_.fence(i).altitude_violations();
    s.geofence_violations = world_.fence(i).horizontal_violations();
    s.time_outside = world_.fence(i).time_outside();
    result.planes.push_back(s);
  }
  run_.flush();
  result.wall_time = wall_seconds() - wall_start_;
  result.cpu_time = process_cpu_seconds() - cpu_start_;
  run_.write_file("summary.yaml", summary_yaml(config_, result));
  return result;
}

void SwarmSimulation::deliver(double t) {
  while (!in_flight_.empty() && in_flight_.begin()->first <= t + 1e-9) {
    const PendingMessage& m = in_flight_.begin()->second;
    agents_[m.to - 1]->receive(m.plan);
    in_flight_.erase(in_flight_.begin());
  }
}

void SwarmSimulation::control(int i, double t) {
  agent::PlanningAgent& a = *agents_[static_cast<std::size_t>(i)];
  PlaneRecord& rec = records_[static_cast<std::size_t>(i)];
  const core::ControlOutput out = a.update(t, world_.measurement(i));
  if (out.planning_due) {
    if (std::optional<agent::PlanRequest> request = a.take_request()) {
      agent::PlanOutcome o = a.solve(*request);
      const bool overrun = o.wall_time > config_.agent.controller.replan_interval;
      if (overrun) ++rec.summary.overruns;
      const agent::PlanOutcome logged = o;
      const agent::Publication pub = a.finish(std::move(o), t);
      if (pub.plan && pub.fresh) {
        const double tube = pub.plan->tube_radius;
        rec.summary.tube_max = std::max(rec.summary.tube_max, tube);
        rec.tube_sum += tube;
        ++rec.summary.tube_plans;
      }
      share(i, t, pub);
      log_.plan(t, a.id(), logged, overrun, pub);
    }
  }
  world_.apply(i, out.command, config_.agent.controller.control_period);

  double err = std::numeric_limits<double>::quiet_NaN();
  if (out.tracking) {
    err = (world_.truth(i).segment<3>(core::ix::kPx) - out.p_desired).norm();
    ++rec.summary.tracking_samples;
    if (err < config_.tracking_threshold) ++rec.summary.tracking_within;
    rec.tracking_error_sum += err;
    rec.summary.tracking_error_max = std::max(rec.summary.tracking_error_max, err);
  }
  world_.log_truth(i, t);
  log_.cycle(t, a.id(), world_.measurement(i).stamp, out, err);
}

void SwarmSimulation::share(int i, double t, const agent::Publication& pub) {
  if (!pub.plan) return;
  // What peers receive: the plan's wire form (float knots, nanosecond stamps), as between processes.
  const core::SharedPlan wire = dds::from_msg(dds::to_msg(*pub.plan));
  const core::AgentId from = agents_[static_cast<std::size_t>(i)]->id();
  for (std::size_t j = 0; j < agents_.size(); ++j) {
    if (agents_[j]->id() == from) continue;
    PlaneSummary& to = records_[j].summary;
    const agent::MessageChannel::Draw d = channel_.draw();
    if (d.lost) {
      ++to.plans_lost;
      continue;
    }
    if (d.held_back) ++to.plans_held_back;
    in_flight_.emplace(t + d.delay, PendingMessage{agents_[j]->id(), wire});
  }
}

}  // namespace

std::uint64_t SimResult::altitude_violations() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.altitude_violations;
  return n;
}
std::uint64_t SimResult::geofence_violations() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.geofence_violations;
  return n;
}
double SimResult::usable_fraction() const {
  std::uint64_t solves = 0, accepted = 0;
  for (const PlaneSummary& p : planes) {
    solves += p.agent.solves;
    accepted += p.agent.controller.accepted;
  }
  return solves == 0 ? 0.0 : static_cast<double>(accepted) / solves;
}
std::uint64_t SimResult::overruns() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.overruns;
  return n;
}
double SimResult::tracking_fraction() const {
  std::uint64_t n = 0, w = 0;
  for (const PlaneSummary& p : planes) {
    n += p.tracking_samples;
    w += p.tracking_within;
  }
  return n == 0 ? 0.0 : static_cast<double>(w) / n;
}

SimResult run_simulation(const SimConfig& config) {
  config.validate();
  SwarmSimulation simulation(config);
  return simulation.fly();
}

bool paper_distances(const std::string& scenario, int planes, double* min_distance,
                     double* mean_closest_pair) {
  if (scenario == "box" && planes == 3) {
    *min_distance = 0.5967;
    *mean_closest_pair = 2.4498;
  } else if (scenario == "search" && planes == 3) {
    *min_distance = 0.2984;
    *mean_closest_pair = 2.2705;
  } else if (scenario == "box" && planes == 4) {
    *min_distance = 0.5567;
    *mean_closest_pair = 1.8259;
  } else {
    return false;
  }
  return true;
}

namespace {
std::string paper_text(double value, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, " (paper %.*f)", digits, value);
  return buf;
}
}  // namespace

std::string summary_text(const SimConfig& config, const SimResult& r) {
  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line, "%s, %d plane(s), %.1f s, seed %llu, loss %.2f\n",
                config.scenario.name.c_str(), config.scenario.planes, r.duration,
                static_cast<unsigned long long>(config.seed), config.messages.loss);
  o << line;
  o << "  plane  track<rho  err mean/max m  plans ok/fail/late  fallback  solve ms mean/max  "
       "iters  overruns  alt/fence viol\n";
  for (const PlaneSummary& p : r.planes) {
    std::snprintf(line, sizeof line,
                  "  %5u  %8.1f%%  %6.3f / %5.3f  %7llu/%llu/%llu  %8llu  %8.1f / %6.1f  %5.1f  "
                  "%8llu  %6llu/%llu\n",
                  p.id, 100.0 * p.tracking_fraction(), p.tracking_error_mean, p.tracking_error_max,
                  static_cast<unsigned long long>(p.agent.controller.accepted),
                  static_cast<unsigned long long>(p.agent.controller.failed),
                  static_cast<unsigned long long>(p.agent.controller.late),
                  static_cast<unsigned long long>(p.agent.controller.fallback_cycles),
                  1e3 * p.solve_wall_mean, 1e3 * p.agent.solve_wall_max, p.iterations_mean,
                  static_cast<unsigned long long>(p.overruns),
                  static_cast<unsigned long long>(p.altitude_violations),
                  static_cast<unsigned long long>(p.geofence_violations));
    o << line;
  }
  std::snprintf(line, sizeof line, "  tracking errors under rho = %.2f m: %.1f %% (paper: 93 %%)\n",
                config.tracking_threshold, 100.0 * r.tracking_fraction());
  o << line;
  double tube_max = 0.0, tube_sum = 0.0;
  std::uint64_t tube_plans = 0;
  for (const PlaneSummary& p : r.planes) {
    tube_max = std::max(tube_max, p.tube_max);
    tube_sum += p.tube_mean * static_cast<double>(p.tube_plans);
    tube_plans += p.tube_plans;
  }
  std::snprintf(line, sizeof line,
                "  usable plans %.1f %% of intervals; tubes published mean %.3f m, largest %.3f m\n",
                100.0 * r.usable_fraction(), tube_plans ? tube_sum / tube_plans : 0.0, tube_max);
  o << line;
  const WorldTotals& w = r.world;
  if (config.scenario.planes > 1) {
    double pm = 0, pa = 0;
    const bool has = paper_distances(config.scenario.name, config.scenario.planes, &pm, &pa);
    std::snprintf(line, sizeof line,
                  "  minimum distance %.3f m%s, average closest-pair distance %.3f m%s\n",
                  w.min_distance, has ? paper_text(pm, 3).c_str() : "", w.mean_closest_pair,
                  has ? paper_text(pa, 2).c_str() : "");
    o << line;
    std::snprintf(line, sizeof line,
                  "  collisions %llu (airframe parts), closest gap %.3f m; hull contacts %llu "
                  "(airframe boxes), closest box gap %.3f m; pair crossings within 1 m %llu\n",
                  static_cast<unsigned long long>(w.collisions), w.min_part_distance,
                  static_cast<unsigned long long>(w.hull_contacts), w.min_box_distance,
                  static_cast<unsigned long long>(w.pair_crossings));
    o << line;
  }
  std::snprintf(line, sizeof line,
                "  altitude violations %llu, geofence violations %llu, solver overruns (> T) "
                "%llu\n  wall time %.1f s, real-time factor %.2f (CPU time %.1f s, all threads)\n",
                static_cast<unsigned long long>(r.altitude_violations()),
                static_cast<unsigned long long>(r.geofence_violations()),
                static_cast<unsigned long long>(r.overruns()), r.wall_time, r.real_time_factor(),
                r.cpu_time);
  o << line;
  return o.str();
}

std::string summary_yaml(const SimConfig& config, const SimResult& r) {
  std::ostringstream o;
  o.precision(8);
  const WorldTotals& w = r.world;
  auto finite = [](double v) { return std::isfinite(v) ? v : -1.0; };
  o << "scenario: " << config.scenario.name << "\nplanes: " << config.scenario.planes
    << "\nseed: " << config.seed << "\nduration: " << r.duration << "\nwall_time: " << r.wall_time
    << "\nreal_time_factor: " << r.real_time_factor() << "\ncpu_time: " << r.cpu_time
    << "\ntracking_fraction: " << r.tracking_fraction()
    << "\nusable_fraction: " << r.usable_fraction()
    << "\nmin_distance: " << finite(w.min_distance) << "\nmean_closest_pair: " << w.mean_closest_pair
    << "\nmin_box_distance: " << finite(w.min_box_distance)
    << "\nmin_part_distance: " << finite(w.min_part_distance) << "\ncollisions: " << w.collisions
    << "\nhull_contacts: " << w.hull_contacts << "\npair_crossings: " << w.pair_crossings
    << "\naltitude_violations: " << r.altitude_violations()
    << "\ngeofence_violations: " << r.geofence_violations() << "\noverruns: " << r.overruns()
    << "\nplanes_detail:\n";
  for (const PlaneSummary& p : r.planes) {
    const agent::AgentStats& a = p.agent;
    o << "  - id: " << p.id << "\n    tracking_fraction: " << p.tracking_fraction()
      << "\n    tracking_error_mean: " << p.tracking_error_mean
      << "\n    tracking_error_max: " << p.tracking_error_max
      << "\n    plans_accepted: " << a.controller.accepted
      << "\n    plans_failed: " << a.controller.failed << "\n    plans_late: " << a.controller.late
      << "\n    fallback_cycles: " << a.controller.fallback_cycles
      << "\n    saturated_cycles: " << a.controller.saturated_cycles
      << "\n    goals_moved: " << a.controller.goals_moved
      << "\n    activation_time: " << a.controller.activation_time << "\n    solves: " << a.solves
      << "\n    solve_wall_mean: " << p.solve_wall_mean << "\n    solve_wall_max: " << a.solve_wall_max
      << "\n    iterations_mean: " << p.iterations_mean << "\n    overruns: " << p.overruns
      << "\n    cold_retries: " << a.cold_retries << "\n    cold_skipped: " << a.cold_skipped
      << "\n    separation_retries: " << a.separation_retries
      << "\n    separation_rescues: " << a.separation_rescues
      << "\n    republished: " << a.republished << "\n    fallback_plans: " << a.fallback_plans
      << "\n    deadline_stops: " << a.deadline_stops
      << "\n    altitude_violations: " << p.altitude_violations
      << "\n    geofence_violations: " << p.geofence_violations
      << "\n    time_outside: " << p.time_outside << "\n    plans_received: " << a.plans_received
      << "\n    plans_lost: " << p.plans_lost << "\n    plans_held_back: " << p.plans_held_back
      << "\n    tube_mean: " << p.tube_mean << "\n    tube_max: " << p.tube_max
      << "\n    plans_rejected: " << a.plans_rejected << "\n";
  }
  return o.str();
}

}  // namespace wingswarm::sim
