#pragma once
// wingswarm-world's body: the World of N planes as a DDS participant. It publishes each plane's
// state at the mocap rate as the mocap gateway would, consumes each plane's command as the RC
// gateway would (the RC failsafe's hold and cut when commands stop), and records what crosses the
// bus into a run folder in the one-process simulator's format (docs/run-folder.md).
//
// Lockstep: the world publishes `clock` at every control step and advances only when every
// active agent has answered it (its status and command stamped with that time): results do not
// depend on the machine's speed. An agent silent for lockstep_timeout is dropped (its plane fails
// safe). Real time: the world steps on the system clock (less --epoch) and applies the newest
// command of each plane at every control period.

#include <atomic>
#include <string>
#include <vector>

#include "wingswarm/dds/security.hpp"

namespace wingswarm::sim {

enum class WorldClock { kReal, kLockstep };

struct WorldOptions {
  std::string config_file;          ///< the swarm's scenario file
  std::vector<std::string> sets;    ///< KEY=VALUE overrides
  int domain = 0;
  std::string profile = "wingswarm.default";
  std::vector<std::string> peers;    ///< initial peers (IPv4); empty: the profile's
  std::string qos_file;
  dds::SecuritySettings security;   ///< DDS Security; identity empty: sim_world
  WorldClock clock = WorldClock::kReal;
  double epoch = 0.0;               ///< real time: swarm time = system clock - epoch [s]
  std::string out_dir;              ///< run folder; empty: none
  double ready_timeout = 120.0;     ///< wait this long for every agent before flying [s, wall]
  double lockstep_timeout = 30.0;   ///< lockstep: an agent silent this long is dropped [s, wall]
  double hold_after = 0.1;          ///< RC: no fresh command this long: hold the last [s]
  double failsafe_after = 0.3;      ///< RC: no fresh command this long: throttle off, neutral [s]
  /// Motion-capture dropouts: plane id, start and length on the flight's clock [s]; no state of
  /// that plane is published meanwhile (a body hidden from the cameras).
  struct Dropout {
    int plane = 0;
    double start = 0.0, duration = 0.0;
  };
  std::vector<Dropout> dropouts;
};

/// Flies the world until the scenario's duration or `stop`. Returns the exit code.
int run_world(const WorldOptions& options, const std::atomic<bool>& stop);

}  // namespace wingswarm::sim
