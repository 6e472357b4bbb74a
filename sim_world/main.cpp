// wingswarm-sim: flies planes in simulation.
//   --scenario box | search: a swarm in one process, in virtual time (receding-horizon NMPC with
//     TVLQR tracking per plane), printing a summary and writing a run folder (docs/run-folder.md).
//   --scenario trim-demo: the trimmed open-loop demonstration flights of one plane.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <fstream>

#include "demo_flight.hpp"
#include "swarm_simulator.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/trim.hpp"

namespace {

int run_trim_demo(const std::string& scenario, const std::string& aircraft,
                  const wingswarm::sim::DemoSettings& settings, const std::string& out_dir) {
  const wingswarm::core::FlightModel model(wingswarm::core::load_aircraft(aircraft));
  std::printf("wingswarm-sim %s: %s (%s)\n", scenario.c_str(), model.parameters().name.c_str(),
              aircraft.c_str());
  std::printf("\nlevel-flight trim table\n  %6s %10s %10s %10s\n", "V m/s", "AoA deg",
              "elev deg", "throttle");
  for (double v = 3.0; v <= 7.0 + 1e-9; v += 1.0) {
    const auto t = wingswarm::core::trim_level_flight(model, v);
    std::printf("  %6.1f %10.2f %10.2f %10.3f%s\n", v, t.wing_angle_of_attack * 57.29578,
                t.x(wingswarm::core::ix::kElevator) * 57.29578,
                t.u(wingswarm::core::iu::kThrottle), t.converged ? "" : "  (no trim)");
  }
  const auto segments = wingswarm::sim::fly_demo(model, settings, out_dir);
  std::printf("\nopen-loop flights from trim at %.1f m/s\n", settings.airspeed);
  std::printf("  %-6s %8s %10s %10s %12s %12s %9s\n", "flight", "time s", "V0 m/s", "V1 m/s",
              "alt chg m", "path dev m", "throttle");
  for (const auto& s : segments) {
    std::printf("  %-6s %8.2f %10.2f %10.2f %12.3f %12.3f %9.3f\n", s.name.c_str(), s.duration,
                s.airspeed_start, s.airspeed_end, s.altitude_change, s.max_path_error,
                s.throttle);
  }
  if (!out_dir.empty()) {
    std::ofstream cfg(out_dir + "/config.yaml");
    cfg << "scenario: " << scenario << "\naircraft: " << aircraft
        << "\nairspeed: " << settings.airspeed << "\nturn_radius: " << settings.turn_radius
        << "\nstep: " << settings.step << "\n";
    std::printf("\nrun folder: %s\n", out_dir.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wingswarm-sim: fly planes in simulation"};
  // A later option overrides an earlier one (scripts/main.sh passes its defaults first).
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  std::string scenario = "trim-demo";
  std::string aircraft = wingswarm::core::default_aircraft_file();
  std::string out_dir;
  wingswarm::sim::DemoSettings demo;
  wingswarm::sim::SimConfig sim;
  app.add_option("--scenario", scenario, "what to fly: box, search (swarm) or trim-demo")
      ->check(CLI::IsMember({"trim-demo", "box", "search"}));
  app.add_option("--aircraft", aircraft, "aircraft YAML file")->check(CLI::ExistingFile);
  app.add_option("--out", out_dir, "run folder to write");
  // trim-demo
  app.add_option("--airspeed", demo.airspeed, "trim-demo: trim airspeed [m/s]")
      ->check(CLI::Range(2.0, 12.0));
  app.add_option("--turn-radius", demo.turn_radius, "trim-demo: level-turn radius [m], > 0 left")
      ->check(CLI::Range(-50.0, 50.0));
  // swarm
  app.add_option("--planes", sim.scenario.planes, "number of planes")->check(CLI::Range(1, 16));
  app.add_option("--duration", sim.scenario.duration, "virtual flight time [s]")
      ->check(CLI::Range(0.1, 1e5));
  app.add_option("--seed", sim.seed, "seed of every random draw");
  app.add_option("--loss", sim.messages.loss, "probability a peer misses a plan")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--delay", sim.messages.delay, "plan transport delay [s]")
      ->check(CLI::Range(0.005, 5.0));
  app.add_option("--jitter", sim.messages.jitter, "extra plan delay, uniform in [0, jitter] [s]")
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--reorder", sim.messages.reorder,
                 "probability a plan message is held back past the sender's next plan")
      ->check(CLI::Range(0.0, 1.0));
  int replan_phases = -1;
  app.add_option("--replan-phases", replan_phases,
                 "distinct replanning phases (0: one per plane, 1: all at once)")
      ->check(CLI::Range(0, 16));
  double retry_separation = -1.0;
  app.add_option("--retry-separation", retry_separation,
                 "separation of the last retry of a failed solve [m] (0: none)")
      ->check(CLI::Range(0.0, 5.0));
  double retry_goal_box = -1.0;
  app.add_option("--retry-goal-box", retry_goal_box,
                 "goal box half-width of the last retry [m]")->check(CLI::Range(0.0, 5.0));
  int max_iterations = -1;
  app.add_option("--max-iterations", max_iterations, "planner iteration limit per solve")
      ->check(CLI::Range(1, 10000));
  int attempt_iterations[3] = {-1, -1, -1};
  app.add_option("--warm-iterations", attempt_iterations[0],
                 "iteration limit of the warm-started attempt (0: --max-iterations)")
      ->check(CLI::Range(0, 10000));
  app.add_option("--cold-iterations", attempt_iterations[1],
                 "iteration limit of the cold retry (0: --max-iterations)")
      ->check(CLI::Range(0, 10000));
  app.add_option("--relaxed-iterations", attempt_iterations[2],
                 "iteration limit of the retry at --retry-separation (0: --max-iterations)")
      ->check(CLI::Range(0, 10000));
  int cold_gate = -1;
  app.add_option("--cold-gate", cold_gate,
                 "the cold retry goes on past this many iterations only if the retry at "
                 "--retry-separation found no plan (0: no gate; default 1: that retry comes first)")
      ->check(CLI::Range(0, 10000));
  int stall_iterations[2] = {-1, -1};
  app.add_option("--warm-stall", stall_iterations[0],
                 "the warm attempt gives way to the cold retry when still infeasible after this "
                 "many iterations (0: never; default: the simulator's)")
      ->check(CLI::Range(0, 10000));
  app.add_option("--cold-stall", stall_iterations[1],
                 "the same for the cold retry, before the retry at --retry-separation")
      ->check(CLI::Range(0, 10000));
  double stall_fraction = -1.0;
  app.add_option("--stall-fraction", stall_fraction,
                 "still infeasible: above this fraction of the guess's infeasibility")
      ->check(CLI::Range(1e-6, 1.0));
  bool fallback_guess = false;
  app.add_flag("--fallback-guess", fallback_guess,
               "with no plan to shift, start the solver from the fallback flown from the "
               "predicted start (default: a straight line)");
  app.add_option("--model-error", sim.world.model_error,
                 "truth parameters scaled by 1 + U(-e, e)")->check(CLI::Range(0.0, 0.49));
  app.add_option("--position-noise", sim.world.position_noise, "mocap sigma [m]")
      ->check(CLI::Range(0.0, 0.1));
  app.add_option("--attitude-noise", sim.world.attitude_noise, "mocap sigma [rad]")
      ->check(CLI::Range(0.0, 0.2));
  app.add_option("--gust", sim.world.gust_sigma, "wind gust sigma per axis [m/s]")
      ->check(CLI::Range(0.0, 5.0));
  app.add_option("--corner-radius", sim.scenario.corner_radius, "box corner radius [m]")
      ->check(CLI::Range(0.0, 2.0));
  double separation = -1.0;
  app.add_option("--separation", separation,
                 "planner separation d between plan centres [m] (default: the planner's)")
      ->check(CLI::Range(0.0, 5.0));
  double recovery_acceleration = -1.0;
  app.add_option("--recovery-acceleration", recovery_acceleration,
                 "opening acceleration asked of a plan that starts inside the separation "
                 "[m/s^2] (0: refuse such a plan; default: the planner's)")
      ->check(CLI::Range(0.0, 100.0));
  std::string midpoint_rows;
  app.add_option("--midpoint-rows", midpoint_rows,
                 "trajectory-obstacle rows at interval midpoints too: on or off (default: the "
                 "planner's)")
      ->check(CLI::IsMember({"on", "off"}));
  double lane[4] = {-1.0, -1.0, -1.0, -1.0};
  app.add_option("--lane-margin", lane[0],
                 "vertical lanes: the tracking margin added to two airframes' vertical extents "
                 "when one passes above the other [m] (0: off, the sphere everywhere; default: "
                 "the planner's)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--lane-roll", lane[1], "vertical lanes: roll bound of a lane's knots [rad]")
      ->check(CLI::Range(1e-3, 1.5708));
  app.add_option("--lane-pitch", lane[2], "vertical lanes: pitch bound of a lane's knots [rad]")
      ->check(CLI::Range(1e-3, 1.5708));
  app.add_option("--lane-reach", lane[3],
                 "vertical lanes: rows whose guess passes within this of the peer horizontally "
                 "take the lane [m]")
      ->check(CLI::Range(0.0, 100.0));
  int lane_first_knot = -1;
  app.add_option("--lane-first-knot", lane_first_knot,
                 "vertical lanes: the first knot whose rows may take a lane")
      ->check(CLI::Range(1, 100));
  std::string linear_solver;
  app.add_option("--linear-solver", linear_solver,
                 "factorization of the planner's KKT systems: structured (ours) or mumps "
                 "(default: the planner's)")
      ->check(CLI::IsMember({"structured", "mumps"}));
  std::string parallel_attempts;
  app.add_option("--parallel-attempts", parallel_attempts,
                 "start the cold retry beside the warm attempt on a second thread, and the retry "
                 "at --retry-separation beside the cold one: on or off (one after the other); the "
                 "flight is the same either way (default: on; off with mumps)")
      ->check(CLI::IsMember({"on", "off"}));
  std::string speculation;
  app.add_option("--speculation", speculation,
                 "while a failed warm attempt's cold retry still runs, fly on in a branch as if it "
                 "fails, kept if it does: on, off, or always (also when it has ended; for tests); "
                 "the flight is the same either way (default: on)")
      ->check(CLI::IsMember({"on", "off", "always"}));
  CLI11_PARSE(app, argc, argv);

  try {
    if (scenario == "trim-demo") return run_trim_demo(scenario, aircraft, demo, out_dir);
    // Parsed values on top of the airframe's defaults.
    wingswarm::sim::SimConfig config = wingswarm::sim::SimConfig::defaults(aircraft);
    config.seed = sim.seed;
    config.scenario = sim.scenario;
    config.scenario.name = scenario;
    config.world = sim.world;
    config.messages = sim.messages;
    config.out_dir = out_dir;
    if (separation >= 0.0) config.planner.separation = separation;
    if (recovery_acceleration >= 0.0) {
      config.planner.separation_recovery_acceleration = recovery_acceleration;
    }
    if (!midpoint_rows.empty()) config.planner.midpoint_collision_rows = midpoint_rows == "on";
    if (lane[0] >= 0.0) config.planner.lane_margin = lane[0];
    if (lane[1] >= 0.0) config.planner.lane_roll_limit = lane[1];
    if (lane[2] >= 0.0) config.planner.lane_pitch_limit = lane[2];
    if (lane[3] >= 0.0) config.planner.lane_reach = lane[3];
    if (lane_first_knot > 0) config.planner.lane_first_knot = lane_first_knot;
    if (!linear_solver.empty()) {
      config.planner.linear_solver = linear_solver == "mumps" ? wingswarm::core::LinearSolver::kMumps
                                                              : wingswarm::core::LinearSolver::kStructured;
    }
    if (!parallel_attempts.empty()) config.parallel_attempts = parallel_attempts == "on";
    if (!speculation.empty()) config.speculation = wingswarm::sim::parse_speculation(speculation);
    if (replan_phases >= 0) config.replan_phases = replan_phases;
    if (retry_separation >= 0.0) config.retry_separation = retry_separation;
    if (retry_goal_box >= 0.0) config.retry_goal_box = retry_goal_box;
    if (max_iterations > 0) config.planner.max_iterations = max_iterations;
    if (fallback_guess) config.controller.guess_from_fallback = true;
    if (stall_iterations[0] >= 0) config.warm_stall_iterations = stall_iterations[0];
    if (stall_iterations[1] >= 0) config.cold_stall_iterations = stall_iterations[1];
    if (stall_fraction > 0.0) config.stall_fraction = stall_fraction;
    if (attempt_iterations[0] >= 0) config.warm_max_iterations = attempt_iterations[0];
    if (attempt_iterations[1] >= 0) config.cold_max_iterations = attempt_iterations[1];
    if (attempt_iterations[2] >= 0) config.relaxed_max_iterations = attempt_iterations[2];
    if (cold_gate >= 0) config.cold_gate_iterations = cold_gate;
    std::printf("wingswarm-sim %s: %d plane(s), %.1f s, seed %llu%s%s\n", scenario.c_str(),
                config.scenario.planes, config.scenario.duration,
                static_cast<unsigned long long>(config.seed), out_dir.empty() ? "" : ", run folder ",
                out_dir.c_str());
    const wingswarm::sim::SimResult result = wingswarm::sim::run_simulation(config);
    std::printf("%s", wingswarm::sim::summary_text(config, result).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
