// Solve time of the trajectory optimizer in a receding-horizon sequence: one plane on a 3 m level
// turn at 4 m/s, replanning every T = 0.2 s toward the point one horizon ahead, among peers that
// circle the same turn the other way at other heights (so their plans conflict with the plane's
// unconstrained plan again and again). Cold: every solve from the straight-line guess with a fresh
// Ipopt state; warm: from the previous plan (and, optionally, its multipliers shifted by T). Each
// benchmark run flies `warmup` replans in which the peers close in from three times their height
// offsets to their own (a plane that joins a crowded circle from level flight meets its first
// peer within half a gap, 0.17 s at 7 peers, and no plane can climb or dive 0.35 m that fast),
// then `steps` replans in the crowd, and reports over those the median and 99th percentile of
// the solve wall time, the median iteration count and how many solves were not usable.
//
// For load-independent counts (valgrind --tool=callgrind, Ipopt iterations), two environment
// variables: WINGSWARM_BENCH_CPU_BUDGET=<seconds> replaces the planner's 1 s CPU budget (under
// valgrind the solves run ~50 times slower and would be cut short), and
// WINGSWARM_BENCH_IPOPT="name=value,name=value" adds Ipopt options (for experiments; the warm-start
// options that the optimizer sets per solve override these). WINGSWARM_BENCH_VERBOSE=1 prints
// every solve's status, iterations and time to stderr.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/trajectory_optimizer.hpp"
#include "wingswarm/core/trim.hpp"

namespace {

using namespace wingswarm::core;  // NOLINT(google-build-using-namespace): benchmark file

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The environment's overrides of the settings (see the file comment).
void apply_environment(PlannerSettings* settings) {
  if (const char* budget = std::getenv("WINGSWARM_BENCH_CPU_BUDGET")) {
    settings->cpu_time_budget = std::atof(budget);
  }
  if (const char* options = std::getenv("WINGSWARM_BENCH_IPOPT")) {
    std::string list = options;
    std::size_t start = 0;
    while (start < list.size()) {
      const std::size_t comma = std::min(list.find(',', start), list.size());
      const std::string item = list.substr(start, comma - start);
      if (const std::size_t eq = item.find('='); eq != std::string::npos) {
        settings->ipopt_options[item.substr(0, eq)] = item.substr(eq + 1);
      }
      start = comma + 1;
    }
  }
}

bool verbose() {
  const char* v = std::getenv("WINGSWARM_BENCH_VERBOSE");
  return v != nullptr && v[0] == '1';
}

constexpr double kRadius = 3.0, kSpeed = 4.0, kT = 0.2;

// Peer i circles clockwise, 0.6 m + 0.15 m * (i/2) above or below the plane's height, phases
// spread around the circle: closer than the inflated separation (0.94 m at h = 0.1 s), so every
// meeting is a conflict to resolve, yet each can be resolved by climbing or diving.
// `spread` scales the height offsets (1: the crowd; larger while it closes in).
SharedPlan peer_plan(int i, int peers, double t0, double spread) {
  SharedPlan plan;
  plan.agent_id = static_cast<AgentId>(10 + i);
  plan.start = t0;
  plan.stamp = t0;
  const double dz = spread * (i % 2 == 0 ? 1.0 : -1.0) * (0.6 + 0.15 * (i / 2));
  const double phase = 2.0 * M_PI * (i + 0.5) / peers;
  const double rate = -kSpeed / kRadius;
  for (int k = 0; k <= 12; ++k) {
    const double t = t0 + 0.1 * k, a = phase + rate * t;
    PlanKnot knot;
    knot.t = 0.1 * k;
    knot.p_W << kRadius * std::sin(a), -kRadius * std::cos(a), 2.0 + dz;
    knot.v_W << kRadius * rate * std::cos(a), kRadius * rate * std::sin(a), 0.0;
    plan.knots.push_back(knot);
  }
  return plan;
}

void BM_RecedingHorizonSolve(benchmark::State& state) {
  const int intervals = static_cast<int>(state.range(0));
  const int peers = static_cast<int>(state.range(1));
  const bool warm_starts = state.range(2) != 0;         // 1: plan + multipliers, 2: plan only
  const bool multipliers = state.range(2) == 1;
  const int pairing = static_cast<int>(state.range(3));
  const bool mumps = state.range(4) == 1;
  const bool hard_final_box = state.range(5) == 0;
  const int warmup = 10, steps = 50;
  static const FlightModel model(load_aircraft(default_aircraft_file()));
  static const TrimResult trim = trim_level_flight(model, kSpeed);
  PlannerSettings settings = PlannerSettings::defaults(model.parameters());
  settings.intervals = intervals;
  if (pairing == 1) {
    settings.pairing = CollisionPairing::kWindow;  // the paper's every-pair form
  } else if (pairing == 2) {
    settings.pairing = CollisionPairing::kWindow;
    settings.pairing_window = 0.15;
  }
  if (mumps) settings.linear_solver = LinearSolver::kMumps;
  if (hard_final_box) settings.final_box_penalty = 0.0;
  apply_environment(&settings);
  double min_separation = 1e9;
  std::vector<double> times;
  std::vector<int> iterations;
  int unusable = 0;
  for (auto _ : state) {
    times.clear();
    iterations.clear();
    unusable = 0;
    TrajectoryOptimizer optimizer(model, settings, now);
    HermiteTrajectory previous;
    WarmStart warm;
    StateVector start = trim.x;
    start.segment<3>(ix::kPx) << 0.0, -kRadius, 2.0;
    for (int i = 0; i < warmup + steps; ++i) {
      const double t0 = kT * i;
      const bool measured = i >= warmup;
      const double spread = measured ? 1.0 : 3.0 - 2.0 * i / warmup;
      TrajectoryObstacleMap map(1);
      for (int j = 0; j < peers; ++j) map.update(peer_plan(j, peers, t0, spread));
      PlanningProblem p;
      p.t0 = t0;
      p.x_start = start;
      const double angle = (t0 + 1.0) * kSpeed / kRadius;
      p.x_goal = trim.x;
      p.x_goal.segment<3>(ix::kPx) << kRadius * std::sin(angle), -kRadius * std::cos(angle), 2.0;
      p.x_goal(ix::kYaw) = angle;
      p.x_ref = trim.x;
      p.u_ref = trim.u;
      p.h_guess = 1.0 / intervals;
      p.obstacles = &map;
      const bool use_warm = warm_starts && !previous.empty();
      if (use_warm) {
        p.initial_guess = &previous;
        if (multipliers) p.warm_start = &warm;
        p.multiplier_shift = kT;
      }
      PlanResult r;
      if (use_warm) {
        r = optimizer.solve(p);
      } else {
        TrajectoryOptimizer fresh(model, settings, now);
        r = fresh.solve(p);
      }
      if (measured) {
        times.push_back(r.solve_time);
        iterations.push_back(r.iterations);
      }
      if (verbose()) {
        std::fprintf(stderr, "solve %2d: %-15s %3d iterations %7.2f ms, %d rows\n", i,
                     to_string(r.status), r.iterations, 1e3 * r.solve_time,
                     r.collision_constraints);
      }
      if (r.usable()) {
        // Safety: the true distance to every peer's plan over the first interval T (the part that
        // is flown before the next plan), sampled every 1 ms.
        for (double t = t0; measured && t <= t0 + kT; t += 1e-3) {
          min_separation = std::min(min_separation, map.clearance(r.plan.state(t).segment<3>(ix::kPx), t));
        }
        previous = r.plan;
        warm = r.warm_start;
        start = previous.state(t0 + kT);
      } else {
        if (measured) ++unusable;
        // Keep flying the previous plan (as the controller would) or, without one, the trim.
        if (!previous.empty()) {
          start = previous.state(t0 + kT);
          previous = previous.shifted(kT);
        }
      }
    }
  }
  std::sort(times.begin(), times.end());
  std::sort(iterations.begin(), iterations.end());
  const auto pct = [&](double q) {
    return times[std::min(times.size() - 1, static_cast<std::size_t>(q * static_cast<double>(times.size())))];
  };
  state.counters["median_ms"] = 1e3 * pct(0.5);
  state.counters["p99_ms"] = 1e3 * pct(0.99);
  state.counters["max_ms"] = 1e3 * times.back();
  state.counters["median_iters"] = iterations[iterations.size() / 2];
  double total_iterations = 0.0;
  for (int it : iterations) total_iterations += it;
  state.counters["total_iters"] = total_iterations;
  state.counters["max_iters"] = iterations.back();
  state.counters["unusable"] = unusable;
  state.counters["solves"] = static_cast<double>(times.size());
  if (peers > 0) state.counters["min_sep_m"] = min_separation;
}

// Arguments: intervals N, peers, start (0 cold, 1 warm: previous plan and multipliers, 2 warm:
// previous plan only), pairing (0 interpolated, 1 every pair, 2 window 0.15 s), linear solver (0
// ours, 1 MUMPS), final box (1 elastic, the default; 0 hard, the paper's).
BENCHMARK(BM_RecedingHorizonSolve)
    ->ArgsProduct({{10}, {0, 1, 3, 7, 15}, {0, 1, 2}, {0}, {0}, {1}})
    ->ArgsProduct({{10}, {0, 1, 3, 7, 15}, {1}, {0}, {0}, {0}})
    ->ArgsProduct({{10}, {0, 3, 7}, {0, 1}, {0}, {1}, {1}})
    ->ArgsProduct({{20}, {0, 3, 7}, {0, 1}, {0}, {0}, {1}})
    ->ArgsProduct({{10}, {3}, {1}, {1, 2}, {0}, {1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
