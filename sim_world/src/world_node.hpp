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
//
// --io lab (real time only): no state is published and no command obeyed over DDS; the world is
// the lab (lab_io.hpp): a Motive server streams the noisy poses over NatNet and a relay per plane
// on a pty decodes rc_gateway's MSP frames, whose output the plane flies. It still reads the bus
// to record what each stage saw (the mocap gateway's states, the agents' status and plans).

#include <atomic>
#include <string>
#include <vector>

#include "wingswarm/dds/security.hpp"

namespace wingswarm::sim {

enum class WorldClock { kReal, kLockstep };

/// Where the world meets the swarm: over DDS (state out, command in, as the gateways would), or
/// at the lab's own interfaces (NatNet out, MSP over a pty per plane in; lab_io.hpp).
enum class WorldIo { kDds, kLab };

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

  WorldIo io = WorldIo::kDds;
  std::string lab_file;             ///< kLab: the lab file (config/lab-sim/lab.yaml)
  /// kLab: where plane N's pty is linked for its rc_gateway: pty_dir/planeN; empty: OUT/ptys.
  std::string pty_dir;
  double launch_hold = -1.0;        ///< kLab: overrides the lab file's launch_hold if >= 0 [s]
  bool wait_for_agents = true;      ///< false: fly at once (a command source without status)
  /// Faults at the lab's edges, on the flight's clock [s]: the NatNet stream stops for a while
  /// (the server answers on), Motive restarts (frame counter and clock from zero), a plane's
  /// serial line dies (its pty closed).
  struct Pause {
    double start = 0.0, duration = 0.0;
  };
  std::vector<Pause> natnet_pauses;
  std::vector<double> natnet_restarts;
  struct LineCut {
    int plane = 0;
    double at = 0.0;
  };
  std::vector<LineCut> pty_closes;
};

/// Flies the world until the scenario's duration or `stop`. Returns the exit code.
int run_world(const WorldOptions& options, const std::atomic<bool>& stop);

}  // namespace wingswarm::sim
