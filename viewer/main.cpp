// wingswarm-view: the swarm in the browser (docs/viewer.md).
//   wingswarm-view [--domain D] [--profile NAME] [--config FILE] [--port P]   live, over DDS
//   wingswarm-view RUN_DIR [--speed X] [--paused] [--port P]                  replay of a run

#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>
#include <thread>

#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/dds/security_options.hpp"
#include "wingswarm/viewer/view_server.hpp"

namespace {

namespace viewer = wingswarm::viewer;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// The capture volume, planes and airframe of a scenario file.
viewer::Scene scene_of(const std::string& config_file) {
  viewer::Scene s;
  s.source = "live";
  if (config_file.empty()) return s;
  const wingswarm::agent::SwarmConfig c = wingswarm::agent::load_swarm_config(config_file);
  c.validate();
  s.geofence = c.geofence;
  s.planes = c.scenario.planes;
  s.tube_radius = c.agent.controller.tube_radius;
  const wingswarm::core::AircraftParameters a = wingswarm::core::load_aircraft(
      c.aircraft_file.empty() ? wingswarm::core::default_aircraft_file() : c.aircraft_file);
  s.airframe = {a.length, a.span, a.height};
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "wingswarm-view: a live 3-D view of the swarm in the browser, or the replay of a "
      "run folder"};
  std::string run_dir, config_file, aircraft;
  viewer::ServerSettings server;
  viewer::LiveSourceSettings live;
  double speed = 1.0, trail = 3.0, silent_after = 0.3;
  bool paused = false;
  app.add_option("run", run_dir, "run folder to replay (none: the live swarm on --domain)");
  app.add_option("--port", server.port, "HTTP port on localhost (0: any free one)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--host", server.host, "address to listen on")->capture_default_str();
  app.add_option("--rate", server.rate, "frames per second at most, (0, 30]")
      ->check(CLI::Range(0.1, 30.0))
      ->capture_default_str();
  app.add_option("--trail", trail, "trail length [s]")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--silent-after", silent_after,
                 "an agent without a status for this long is shown silent [s]")
      ->check(CLI::Range(0.05, 10.0))
      ->capture_default_str();
  app.add_option("--domain", live.domain, "live: DDS domain of the swarm")
      ->check(CLI::Range(0, 232))
      ->capture_default_str();
  app.add_option(
      "--profile", live.profile,
      "live: DDS participant profile, as the swarm's (wingswarm fly: wingswarm.loopback)");
  app.add_option("--qos-file", live.qos_file,
                 "live: Fast DDS XML profiles (default: the project's)");
  app.add_option("--peers", live.peers, "live: initial peers' IPv4 addresses (A,B,...)")
      ->delimiter(',');
  wingswarm::dds::add_security_options(app, &live.security, "recorder");
  app.add_option("--config", config_file,
                 "live: the swarm's scenario file (capture volume, planes, airframe)")
      ->check(CLI::ExistingFile);
  app.add_option("--speed", speed, "replay: seconds of the run per wall second, (0, 100]")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  app.add_flag("--paused", paused, "replay: start paused");
  app.add_option("--aircraft", aircraft,
                 "replay: aircraft file, when config.yaml's does not exist on this machine");
  CLI11_PARSE(app, argc, argv);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a browser that goes away is a failed write, not a death

  try {
    std::unique_ptr<viewer::FrameSource> source;
    std::string what;
    if (!run_dir.empty()) {
      viewer::ReplaySettings rs;
      rs.trail_seconds = trail;
      rs.silent_after = silent_after;
      rs.aircraft_override = aircraft;
      auto swarm = std::make_shared<const viewer::ReplaySwarm>(run_dir, rs);
      char span[64];
      std::snprintf(span, sizeof span, "%d planes, %.1f s", swarm->scene().planes,
                    swarm->t_end() - swarm->t_begin());
      what = "replay of " + run_dir + ", " + span;
      source =
          std::make_unique<viewer::ReplayFrames>(swarm, speed, paused, viewer::steady_seconds());
    } else {
      viewer::Scene scene = scene_of(config_file);
      scene.title = "domain " + std::to_string(live.domain);
      scene.silent_after = silent_after;
      live.model.planes = scene.planes;
      live.model.trail_seconds = trail;
      live.model.silent_after = silent_after;
      what = "live, DDS domain " + std::to_string(live.domain);
      source = std::make_unique<viewer::LiveFrames>(scene, live);
    }
    viewer::ViewServer view(*source, server);
    std::printf("wingswarm-view: %s (%s)\n", view.url().c_str(), what.c_str());
    std::fflush(stdout);
    while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    view.stop();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-view: %s\n", e.what());
    return 1;
  }
  return 0;
}
