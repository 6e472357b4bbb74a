// wingswarm-sim: flies planes in simulation. Today: the trimmed demonstration flights of one
// plane (level flight, a level turn, a throttle-cut glide), with a printed summary.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <fstream>

#include "demo_flight.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/trim.hpp"

int main(int argc, char** argv) {
  CLI::App app{"wingswarm-sim: fly planes in simulation"};
  std::string scenario = "trim-demo";
  std::string aircraft = wingswarm::core::default_aircraft_file();
  std::string out_dir;
  wingswarm::sim::DemoSettings settings;
  app.add_option("--scenario", scenario, "what to fly")->check(CLI::IsMember({"trim-demo"}));
  app.add_option("--aircraft", aircraft, "aircraft YAML file")->check(CLI::ExistingFile);
  app.add_option("--airspeed", settings.airspeed, "trim airspeed [m/s]")->check(CLI::Range(2.0, 12.0));
  app.add_option("--turn-radius", settings.turn_radius, "level-turn radius [m], > 0 left")
      ->check(CLI::Range(-50.0, 50.0));
  app.add_option("--out", out_dir, "run folder to write (CSV per segment)");
  CLI11_PARSE(app, argc, argv);

  try {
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
