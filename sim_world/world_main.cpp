// wingswarm-world: the simulated world of a swarm as its own process over DDS (DESIGN.md,
// sim_world): planes' truth, state at the mocap rate, commands consumed as the RC gateway would.
//   wingswarm-world --config FILE [--domain D] [--profile NAME] [--clock real|lockstep] [--out DIR]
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
  wingswarm::dds::add_security_options(app, &o.security, "sim_world");
  CLI11_PARSE(app, argc, argv);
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
