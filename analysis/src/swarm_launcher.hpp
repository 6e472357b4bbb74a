#pragma once
// `wingswarm fly`: a distributed flight on this machine. It writes the scenario file, starts
// wingswarm-world and one wingswarm-agent per plane as separate processes on one DDS domain, shows
// the flight's progress, stops every process cleanly at the end, on Ctrl-C or when the world dies
// (no orphans), merges what the agents wrote into the world's run folder in the one-process
// simulator's format, and prints the summary: collisions, distances, tracking, solve-time
// percentiles, deadline misses, plans received and plan latency; in a network lab also what the
// network dropped and what each agent measured of its peers' plans (network.yaml).
//
// --io lab: the exact processes of a real flight, with the world as the lab (docs/lab-sim.md):
// wingswarm-world --io lab (Motive over NatNet, a PPM relay per plane on a pty), one
// wingswarm-mocap, and per plane one wingswarm-agent and one rc_gateway, all from a lab folder's
// config files (config/lab-sim/). Each rc_gateway is started once the world has linked the ptys,
// with --port OUT/ptys/planeN. The summary adds the chain's latency (chain_latency.hpp).

#include <atomic>
#include <string>
#include <utility>
#include <vector>

namespace wingswarm::analysis {

struct FlyOptions {
  std::string config_file;         ///< scenario file to start from; empty: the defaults
  std::vector<std::string> sets;   ///< KEY=VALUE overrides (--scenario etc. become these)
  std::string clock = "real";      ///< real | lockstep
  std::string out_dir;             ///< run folder
  int domain = 0;                  ///< DDS domain
  /// Participant profile of every process; empty: wingswarm.loopback on one host, wingswarm.udp
  /// between namespaces.
  std::string profile;
  /// "local": every process on this host's network; "netns": the world and each agent its own
  /// host in a network lab (netlab.hpp), with config.network's loss and link cut.
  std::string hosts = "local";
  /// netns only: discovery by multicast (true) or by initial peers with multicast blocked.
  bool multicast = true;
  /// DDS Security folder (scripts/swarm_pki.sh) for the world and every agent; empty: off.
  std::string secure_dir;
  std::string agent_exe, world_exe;  ///< empty: beside this program (build tree)
  /// "dds": the world publishes state and obeys commands over DDS; "lab": the world is the lab,
  /// and the mocap gateway and an rc_gateway per plane fly too.
  std::string io = "dds";
  /// lab: the folder of lab.yaml, mocap.yaml and rc_gateway_N.yaml; empty: config/lab-sim.
  std::string lab_dir;
  std::string mocap_exe, rc_gateway_exe;  ///< empty: the build tree's
  /// lab: the command source is `wingswarm steps` for plane 1 instead of the agents (the axis and
  /// sign check), with these arguments (e.g. --amplitude 0.2); the world does not wait.
  bool surface_steps = false;
  std::vector<std::string> steps_args;
  std::string tool_exe;  ///< `wingswarm` for the steps; empty: this program
  /// Every agent's --command-latency [s] (its state predicted that far past the cycle); < 0: the
  /// agents' default (none).
  double command_latency = -1.0;
  bool progress = true;            ///< a progress line on the terminal
  double stop_timeout = 2.0;       ///< a process not gone this long after SIGTERM is killed [s]
  /// Per agent id (1-based), extra seconds before it starts (start-order tests); may be empty.
  std::vector<double> agent_delays;
  double world_delay = 0.0;        ///< seconds before the world starts
  std::vector<std::string> world_args;  ///< more arguments of wingswarm-world (e.g. --dropout)
  /// Fault drills: (agent id, seconds after the launch) at which that agent gets SIGKILL.
  std::vector<std::pair<int, double>> kill_agents;
  /// The live view: wingswarm-view on this TCP port of localhost beside the flight, stopped with
  /// it (its CPU time in processes.yaml); < 0: none.
  int view_port = -1;
  std::string view_exe;            ///< empty: beside this program (build tree)
};

/// What a flight left; every figure from the run folder.
struct FlySummary {
  int world_exit = -1;
  std::vector<int> agent_exits;    ///< per agent
  std::vector<int> gateway_exits;  ///< lab: per rc_gateway
  std::string text;                ///< the printed summary
};

/// A scenario file's text: `config_file` (empty: the defaults) with the KEY=VALUE `sets` applied,
/// validated. @throws std::exception naming what is wrong.
std::string scenario_file_text(const std::string& config_file, const std::vector<std::string>& sets);

/// Flies; returns the summary. `stop` (e.g. set by SIGINT) ends the flight early.
/// @throws std::exception for a bad configuration or a process that cannot start.
FlySummary fly_distributed(const FlyOptions& options, const std::atomic<bool>& stop);

/// Merges the agents' tables (OUT/agents/N/*.csv) into OUT's, sorted by time, with the tracking
/// error of each command against the truth; writes OUT/summary.yaml; returns the summary text.
std::string merge_distributed_run(const std::string& out_dir);

/// The shipped lab folder of the source tree (config/lab-sim).
std::string default_lab_dir();

}  // namespace wingswarm::analysis
