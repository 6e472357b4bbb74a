// wingswarm-sim: flies planes in simulation, in one process.
//   --scenario box | search: a swarm in virtual time (one PlanningAgent per plane, the very class
//     each wingswarm-agent process drives), printing a summary and writing a run folder
//     (docs/run-folder.md). For studies and fast tests; `wingswarm fly` flies the same scenario
//     as separate processes over DDS.
//   --scenario trim-demo: the trimmed open-loop demonstration flights of one plane.
// Settings: the scenario file (--config, the run folder's config.yaml format), then the named
// options below, then any --set KEY=VALUE, each over the one before.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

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
  CLI::App app{"wingswarm-sim: fly planes in simulation, in one process"};
  // A later option overrides an earlier one (scripts pass their defaults first).
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  std::string scenario = "trim-demo";
  std::string aircraft;
  std::string config_file;
  std::string out_dir;
  std::vector<std::string> sets;
  wingswarm::sim::DemoSettings demo;
  app.add_option("--scenario", scenario, "what to fly: box, search (swarm) or trim-demo")
      ->check(CLI::IsMember({"trim-demo", "box", "search"}));
  app.add_option("--config", config_file, "scenario file (YAML, as a run folder's config.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--aircraft", aircraft, "aircraft YAML file")->check(CLI::ExistingFile);
  app.add_option("--out", out_dir, "run folder to write");
  app.add_option("--set", sets, "KEY=VALUE: any setting of the scenario file, e.g. "
                                "--set world.gust_sigma=0.3 (repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  // trim-demo
  app.add_option("--airspeed", demo.airspeed, "trim-demo: trim airspeed [m/s]")
      ->check(CLI::Range(2.0, 12.0));
  app.add_option("--turn-radius", demo.turn_radius, "trim-demo: level-turn radius [m], > 0 left")
      ->check(CLI::Range(-50.0, 50.0));
  // The swarm options a study varies most; each is a --set of the same key.
  const std::vector<std::pair<const char*, const char*>> named = {
      {"planes", "scenario.planes"},          {"duration", "scenario.duration"},
      {"seed", "seed"},                       {"loss", "messages.loss"},
      {"delay", "messages.delay"},            {"jitter", "messages.jitter"},
      {"reorder", "messages.reorder"},        {"model-error", "world.model_error"},
      {"position-noise", "world.position_noise"}, {"attitude-noise", "world.attitude_noise"},
      {"gust", "world.gust_sigma"},           {"corner-radius", "scenario.corner_radius"},
      {"separation", "planner.separation"},   {"linear-solver", "planner.linear_solver"},
      {"max-iterations", "planner.max_iterations"}, {"retry-separation", "retry_separation"}};
  std::vector<std::string> named_values(named.size());
  for (std::size_t i = 0; i < named.size(); ++i) {
    app.add_option(std::string("--") + named[i].first, named_values[i],
                   std::string("sets ") + named[i].second);
  }
  CLI11_PARSE(app, argc, argv);

  try {
    if (!config_file.empty() && app.count("--scenario") == 0) {
      scenario = wingswarm::agent::load_swarm_config(config_file).scenario.name;
    }
    if (scenario == "trim-demo") {
      if (aircraft.empty()) aircraft = wingswarm::core::default_aircraft_file();
      return run_trim_demo(scenario, aircraft, demo, out_dir);
    }
    wingswarm::sim::SimConfig config =
        config_file.empty()
            ? wingswarm::sim::SimConfig::defaults(
                  aircraft.empty() ? wingswarm::core::default_aircraft_file() : aircraft)
            : wingswarm::agent::load_swarm_config(config_file);
    if (!aircraft.empty() && !config_file.empty()) {
      wingswarm::agent::set_field(&config, "aircraft_file=" + aircraft);
    }
    wingswarm::agent::set_field(&config, "scenario.name=" + scenario);
    for (std::size_t i = 0; i < named.size(); ++i) {
      if (!named_values[i].empty()) {
        wingswarm::agent::set_field(&config, std::string(named[i].second) + "=" + named_values[i]);
      }
    }
    for (const std::string& s : sets) wingswarm::agent::set_field(&config, s);
    config.out_dir = out_dir;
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
