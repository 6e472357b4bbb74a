// wingswarm-agent: one plane's planning agent, an independent DDS participant (DESIGN.md).
//   wingswarm-agent --id N --config FILE [--domain D] [--profile NAME] [--clock real|lockstep]
// Ctrl-C or SIGTERM ends it cleanly.

#include <CLI/CLI.hpp>

#include <signal.h>

#include <atomic>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "agent_node.hpp"
#include "wingswarm/dds/security_options.hpp"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wingswarm-agent: one plane's planning agent over DDS"};
  wingswarm::agent::AgentOptions o;
  std::string clock = "real";
  app.add_option("--id", o.id, "plane id, 1..planes of the scenario")->required()
      ->check(CLI::Range(1, 64));
  app.add_option("--config", o.config_file, "the swarm's scenario file (YAML)")->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", o.sets, "KEY=VALUE: override a setting of the scenario file")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--domain", o.domain, "DDS domain of the swarm")->check(CLI::Range(0, 232));
  app.add_option("--profile", o.profile,
                 "DDS participant profile: wingswarm.default, wingswarm.udp, wingswarm.loopback, "
                 "wingswarm.initial_peers, or one of --qos-file");
  app.add_option("--peers", o.peers,
                 "IPv4 addresses of the other hosts, for discovery without multicast (A,B,...)")
      ->delimiter(',');
  app.add_option("--qos-file", o.qos_file, "Fast DDS XML profiles (default: the project's)")
      ->check(CLI::ExistingFile);
  app.add_option("--clock", clock, "real (system clock) or lockstep (sim_world's clock)")
      ->check(CLI::IsMember({"real", "lockstep"}));
  app.add_option("--epoch", o.epoch, "real time: swarm time = system clock - epoch [s]");
  app.add_option("--out", o.out_dir, "folder for this agent's run tables");
  app.add_option("--lockstep-timeout", o.lockstep_timeout, "lockstep: longest wait for a sample [s]")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--state-timeout", o.state_timeout, "own state older than this: failsafe [s]")
      ->check(CLI::Range(0.001, 10.0));
  app.add_option("--command-latency", o.command_latency,
                 "real time: predict the own state from its stamp to this long after the cycle "
                 "(the command's way to the surfaces) [s]; 0: none")
      ->check(CLI::Range(0.0, 0.5));
  wingswarm::dds::add_security_options(app, &o.security, "agent<id>");
  CLI11_PARSE(app, argc, argv);
  o.clock = clock == "lockstep" ? wingswarm::agent::ClockMode::kLockstep
                                : wingswarm::agent::ClockMode::kReal;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  try {
    return wingswarm::agent::run_agent(o, g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-agent %u: %s\n", o.id, e.what());
    return 1;
  }
}
