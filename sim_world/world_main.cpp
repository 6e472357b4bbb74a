// wingswarm-world: the simulated world of a swarm as its own process over DDS (DESIGN.md,
// sim_world): planes' truth, state at the mocap rate, commands consumed as the RC gateway would.
//   wingswarm-world --config FILE [--domain D] [--profile NAME] [--clock real|lockstep] [--out DIR]
//   wingswarm-world --config FILE --io lab --lab config/lab-sim/lab.yaml --out DIR ...
//     the world as the lab: NatNet server and a PPM relay per plane on a pty (docs/lab-sim.md)
// Ctrl-C or SIGTERM ends it cleanly, keeping the run folder written so far.

#include <CLI/CLI.hpp>

#include <signal.h>

#include <atomic>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "wingswarm/dds/security_options.hpp"
#include "world_node.hpp"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wingswarm-world: the simulated world of a swarm, over DDS"};
  wingswarm::sim::WorldOptions o;
  std::string clock = "real";
  app.add_option("--config", o.config_file, "the swarm's scenario file (YAML)")->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", o.sets, "KEY=VALUE: override a setting of the scenario file")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--domain", o.domain, "DDS domain of the swarm")->check(CLI::Range(0, 232));
  app.add_option("--profile", o.profile, "DDS participant profile (transports)");
  app.add_option("--peers", o.peers,
                 "IPv4 addresses of the other hosts, for discovery without multicast (A,B,...)")
      ->delimiter(',');
  app.add_option("--qos-file", o.qos_file, "Fast DDS XML profiles (default: the project's)")
      ->check(CLI::ExistingFile);
  app.add_option("--clock", clock, "real (system clock) or lockstep (the world's own clock)")
      ->check(CLI::IsMember({"real", "lockstep"}));
  app.add_option("--epoch", o.epoch, "real time: swarm time = system clock - epoch [s]");
  app.add_option("--out", o.out_dir, "run folder to write");
  app.add_option("--ready-timeout", o.ready_timeout, "wait this long for every agent [s]")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--lockstep-timeout", o.lockstep_timeout,
                 "lockstep: an agent silent this long is dropped [s]")->check(CLI::Range(0.1, 3600.0));
  std::vector<std::string> dropouts;
  app.add_option("--dropout", dropouts,
                 "PLANE,START,SECONDS: no state of that plane published for SECONDS from START "
                 "(a body hidden from the cameras; repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  std::string io = "dds";
  app.add_option("--io", io, "dds (state and command over DDS) or lab (NatNet and MSP on ptys)")
      ->check(CLI::IsMember({"dds", "lab"}));
  app.add_option("--lab", o.lab_file, "--io lab: the lab file (config/lab-sim/lab.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--pty-dir", o.pty_dir,
                 "--io lab: link plane N's pty at DIR/planeN (default OUT/ptys)");
  app.add_option("--launch-hold", o.launch_hold,
                 "--io lab: a plane flies its throw until its relay arms, at most this long [s] "
                 "(default: the lab file's launch_hold)")->check(CLI::Range(0.0, 60.0));
  bool no_wait = false;
  app.add_flag("--no-wait", no_wait, "fly at once, without waiting for agents' status");
  std::vector<std::string> pauses, restarts, closes;
  app.add_option("--natnet-pause", pauses,
                 "START,SECONDS: --io lab: no NatNet frame sent for SECONDS from START "
                 "(repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--natnet-restart", restarts,
                 "AT: --io lab: Motive restarts at AT, frame counter and clock from zero "
                 "(repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--close-pty", closes,
                 "PLANE,AT: --io lab: that plane's serial line dies at AT (repeatable)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  wingswarm::dds::add_security_options(app, &o.security, "sim_world");
  CLI11_PARSE(app, argc, argv);
  o.io = io == "lab" ? wingswarm::sim::WorldIo::kLab : wingswarm::sim::WorldIo::kDds;
  o.wait_for_agents = !no_wait;
  const bool lab_only = !pauses.empty() || !restarts.empty() || !closes.empty();
  if (lab_only && o.io != wingswarm::sim::WorldIo::kLab) {
    std::fprintf(stderr, "wingswarm-world: --natnet-pause, --natnet-restart and --close-pty are "
                 "faults of the lab: they need --io lab\n");
    return 2;
  }
  for (const std::string& p : pauses) {
    wingswarm::sim::WorldOptions::Pause x;
    char tail = 0;
    if (std::sscanf(p.c_str(), "%lf,%lf%c", &x.start, &x.duration, &tail) != 2 ||
        !(x.start >= 0.0) || !(x.duration > 0.0)) {
      std::fprintf(stderr, "wingswarm-world: --natnet-pause wants START,SECONDS (start >= 0, "
                   "seconds > 0), not '%s'\n", p.c_str());
      return 2;
    }
    o.natnet_pauses.push_back(x);
  }
  for (const std::string& r : restarts) {
    double at = -1.0;
    char tail = 0;
    if (std::sscanf(r.c_str(), "%lf%c", &at, &tail) != 1 || !(at >= 0.0)) {
      std::fprintf(stderr, "wingswarm-world: --natnet-restart wants AT >= 0 [s], not '%s'\n",
                   r.c_str());
      return 2;
    }
    o.natnet_restarts.push_back(at);
  }
  for (const std::string& c : closes) {
    wingswarm::sim::WorldOptions::LineCut x;
    char tail = 0;
    if (std::sscanf(c.c_str(), "%d,%lf%c", &x.plane, &x.at, &tail) != 2 || x.plane < 1 ||
        !(x.at >= 0.0)) {
      std::fprintf(stderr, "wingswarm-world: --close-pty wants PLANE,AT (plane >= 1, at >= 0), "
                   "not '%s'\n", c.c_str());
      return 2;
    }
    o.pty_closes.push_back(x);
  }
  for (const std::string& d : dropouts) {
    wingswarm::sim::WorldOptions::Dropout x;
    char tail = 0;
    if (std::sscanf(d.c_str(), "%d,%lf,%lf%c", &x.plane, &x.start, &x.duration, &tail) != 3 ||
        x.plane < 1 || !(x.start >= 0.0) || !(x.duration > 0.0)) {
      std::fprintf(stderr, "wingswarm-world: --dropout wants PLANE,START,SECONDS (plane >= 1, "
                   "start >= 0, seconds > 0), not '%s'\n", d.c_str());
      return 2;
    }
    o.dropouts.push_back(x);
  }
  o.clock = clock == "lockstep" ? wingswarm::sim::WorldClock::kLockstep
                                : wingswarm::sim::WorldClock::kReal;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  try {
    return wingswarm::sim::run_world(o, g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-world: %s\n", e.what());
    return 1;
  }
}
