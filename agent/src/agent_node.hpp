#pragma once
// wingswarm-agent's body: one plane's PlanningAgent as an independent DDS participant. It reads
// its own state, every peer's trajectory and, in lockstep, the world's clock; it publishes its
// trajectory, command and status (DESIGN.md, topics).
//
// Real time: the control loop runs at the control period on the swarm clock (the system clock
// less --epoch); a planning thread solves each interval's problem with the wall-clock deadline of
// the interval's end, so the command is never late because a solve is. No plan in time: the
// current plan flies on (it spans the horizon) and is published again; then the fallback.
// Own state missing for more than state_timeout, or not tracked: a fixed-wing failsafe (the
// plane cannot hover): wings-level glide trim, throttle off, announced in status; resumed when
// state is back.
// Lockstep: each clock tick is one control cycle at step * step_size; the agent waits for its
// state of that time and for every peer plan published before it, plans at once, and answers
// with its status and command, so that a slow machine changes timing, never results.

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/dds/security.hpp"

namespace wingswarm::agent {

enum class ClockMode { kReal, kLockstep };

struct AgentOptions {
  core::AgentId id = 0;              ///< plane id, 1..planes of the scenario
  std::string config_file;           ///< the swarm's scenario file
  std::vector<std::string> sets;     ///< KEY=VALUE overrides of it
  int domain = 0;                    ///< DDS domain of the swarm
  std::string profile = "wingswarm.default";  ///< participant profile (transports)
  std::vector<std::string> peers;    ///< initial peers (IPv4); empty: the profile's
  std::string qos_file;              ///< empty: the project's profiles
  dds::SecuritySettings security;    ///< DDS Security; identity empty: agent<id>
  ClockMode clock = ClockMode::kReal;
  double epoch = 0.0;                ///< real time: swarm time = system clock - epoch [s]
  std::string out_dir;               ///< this agent's run-folder tables; empty: none
  double state_timeout = 0.1;        ///< own state older than this: failsafe [s]
  /// Real time: the time from a command's cycle to its acting on the plane [s], >= 0. The
  /// controller runs this far ahead of the clock: a cycle at t computes the command for
  /// t + command_latency (its stamp), from the own state predicted from its stamp to then
  /// (constant velocity and body rates), so the estimate, and x_hat_0 predicted from it, are
  /// where the plane is when the command acts. 0: none (the state taken as it is).
  double command_latency = 0.0;
  double lockstep_timeout = 30.0;    ///< longest wait for a sample in lockstep [s, wall]
  double status_period = 0.1;        ///< real time: status every this [s]
};

/// Runs the agent until `stop` is set (or, in lockstep, the world says the flight is over).
/// Returns the process exit code; prints a one-line summary at the end.
/// @throws std::exception for a bad configuration or a DDS entity that cannot be created.
int run_agent(const AgentOptions& options, const std::atomic<bool>& stop);

}  // namespace wingswarm::agent
