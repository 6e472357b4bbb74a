#pragma once
// The simulated lab at the lab's own interfaces (wingswarm-world --io lab; docs/lab-sim.md):
//   - MotiveServer streams every plane's rigid body as OptiTrack Motive does: NatNet frames of the
//     configured version, Y up, by unicast to each client that sent CONNECT (or to a multicast
//     group), and answers on the command port: CONNECT and DISCOVERY with SERVERINFO,
//     REQUEST_MODELDEF with the rigid bodies' definitions, ECHOREQUEST with its clock.
//   - RelayLink plays one plane's PPM relay at the far end of its serial line: a pseudo-terminal
//     whose slave is linked at a given path (the world's: OUT/ptys/planeN) for rc_gateway to
//     open; it feeds the bytes to the relay firmware's own code (rc_shared's PpmRelay: MSP
//     decoder, frame rules, hold and failsafe), writes its acknowledgements back, and turns the
//     channels it puts out into deflections and throttle through the inverse of that plane's
//     calibration.
// Bad input (datagrams, serial bytes) is dropped and counted, never thrown; setting up (sockets,
// ptys, config) throws an error naming what failed.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "natnet_protocol.hpp"
#include "rc_shared/ppm_relay.hpp"
#include "socket.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/rc/channel_map.hpp"

namespace wingswarm::sim {

/// The simulated lab (config/lab-sim/lab.yaml). Paths are absolute after loading.
struct LabSettings {
  struct NatNet {
    std::string address = "127.0.0.1";  ///< where the command socket binds
    std::uint16_t command_port = 1510;  ///< Motive's command port (UDP)
    bool multicast = false;             ///< frames to multicast_group:data_port; false: unicast
    std::string multicast_group = "239.255.42.99";
    std::uint16_t data_port = 1511;              ///< multicast data port, announced in SERVERINFO
    mocap::natnet::Version version{4, 1, 0, 0};  ///< frame layout streamed (3.0 and later)
    std::uint64_t clock_frequency = 10000000;    ///< server clock [ticks/s]
  };
  /// One plane's serial line.
  struct Relay {
    core::AgentId plane = 0;
    std::string rc_gateway;  ///< that plane's rc_gateway config (its calibration is the relay's)
  };
  NatNet natnet;
  std::vector<Relay> relays;  ///< one per plane of the scenario
  /// Before its relay first arms, a plane flies its launch trim (the throw) for at most this
  /// long [s]; then the relay's output (failsafe while disarmed).
  double launch_hold = 1.0;
  /// The planes sit still at their launch poses, streamed, this long after every agent is ready
  /// before they are thrown [s]: the agents command them disarmed meanwhile, as the RC links need.
  double prelaunch = 2.0;
  std::string file;  ///< where it was read from
};

/// Reads and validates a lab file. @throws core::ConfigError naming the file, key and value.
LabSettings load_lab_settings(const std::string& path);

/// What a MotiveServer did and dropped.
struct MotiveCounters {
  std::uint64_t frames = 0;          ///< frames sent (to every client)
  std::uint64_t connects = 0;        ///< CONNECT and DISCOVERY answered
  std::uint64_t model_requests = 0;  ///< REQUEST_MODELDEF answered
  std::uint64_t echoes = 0;          ///< ECHOREQUEST answered
  std::uint64_t keepalives = 0;
  std::uint64_t malformed = 0;     ///< datagrams whose header or payload does not parse
  std::uint64_t unrecognized = 0;  ///< other message ids (answered UNRECOGNIZED_REQUEST)
  std::uint64_t restarts = 0;
};

/// A NatNet server of the lab's rigid bodies. Not thread-safe: one thread polls and sends.
class MotiveServer {
 public:
  /// @param clock the swarm clock [s]. @throws std::system_error naming natnet.address or port.
  MotiveServer(const LabSettings::NatNet& settings,
               std::vector<mocap::natnet::RigidBodyDescription> bodies,
               std::function<double()> clock);

  /// Answers every queued command packet (never blocks).
  void poll();
  /// Sends one frame of `bodies` (stream axes) whose poses were true at swarm time `t_true`;
  /// returns its frame number.
  std::int32_t send_frame(double t_true, const std::vector<mocap::natnet::RigidBodyPose>& bodies);
  /// Motive restarted: frame counter and server clock from zero, clients forgotten.
  void restart();
  /// The server clock at swarm time t [s since its start].
  double server_time(double t) const { return t - started_; }
  const MotiveCounters& counters() const { return counters_; }
  std::uint16_t command_port() const { return command_port_; }

 private:
  std::uint64_t ticks(double server_seconds) const;
  void answer(std::span<const std::uint8_t> datagram, const mocap::Endpoint& from);

  LabSettings::NatNet settings_;
  std::vector<mocap::natnet::RigidBodyDescription> bodies_;
  std::function<double()> clock_;
  mocap::UdpSocket command_;
  std::unique_ptr<mocap::UdpSocket> data_;  // multicast sender
  std::uint16_t command_port_ = 0;
  std::vector<mocap::Endpoint> clients_;
  double started_ = 0.0;
  std::int32_t next_frame_ = 0;
  MotiveCounters counters_;
  std::vector<std::uint8_t> buffer_;
};

/// One frame the relay decoded and applied.
struct RelayFrame {
  rc::LinkState state = rc::LinkState::kDisarmed;  ///< the relay's state after it
  std::uint8_t count = 0;
  /// The relay's output after it [us]: the frame's pulses (clamped to the safe ranges) while
  /// armed, the failsafe pulses while disarmed or in failsafe.
  std::uint16_t pulses[rc::kMaxChannels] = {};
};

/// A plane's rigid body as Motive streams it (Y up: x_M = x_W, y_M = z_W, z_M = -y_W), for a body
/// defined with its axes along Motive's while the plane sat level with its nose along x_M.
mocap::natnet::RigidBodyPose motive_rigid_body(std::int32_t id, const Eigen::Vector3d& p_W,
                                               const Eigen::Matrix3d& R_WB, bool tracked);

/// One plane's relay on a pseudo-terminal. Not thread-safe.
class RelayLink {
 public:
  /// Opens a pty and links its slave at `link_path` (replacing a stale link).
  /// @throws std::runtime_error naming the path or the calibration if it cannot.
  RelayLink(core::AgentId plane, const std::string& link_path, const rc::Calibration& calibration,
            const rc::FailsafePolicy& policy);
  ~RelayLink();
  RelayLink(const RelayLink&) = delete;
  RelayLink& operator=(const RelayLink&) = delete;

  /// Reads what the gateway wrote, feeds it to the relay at relay clock now_us, writes the
  /// acknowledgements; the frames decoded, in order.
  std::vector<RelayFrame> poll(std::uint32_t now_us);
  /// The line goes dead (a USB cable pulled): the pty is closed; the relay sees no more bytes.
  void close();
  bool open() const { return master_ >= 0; }

  rc::LinkState state() const { return relay_.state(); }
  bool ever_armed() const { return ever_armed_; }
  /// What the plane flies now: the relay's output channels through the inverse calibration.
  core::ActuatorCommand output() const;
  const std::uint16_t* channels() const { return relay_.channels(); }
  std::uint8_t count() const { return relay_.count(); }
  const rc::ChannelMap& channel_map() const { return map_; }
  const rc::RelayStats& stats() const { return relay_.stats(); }
  std::uint32_t failsafe_events() const { return relay_.failsafe().failsafe_events(); }
  const rc::MspDecoderStats& decoder_stats() const { return relay_.decoder_stats(); }
  /// Bytes the pty would not take (acknowledgements lost) and read errors.
  std::uint64_t write_shortfalls() const { return write_shortfalls_; }
  core::AgentId plane() const { return plane_; }

 private:
  static rc::RelaySettings relay_settings(const rc::ChannelMap& map,
                                          const rc::FailsafePolicy& policy);

  core::AgentId plane_;
  std::string link_path_;
  rc::ChannelMap map_;
  rc::PpmRelay relay_;
  int master_ = -1;
  int slave_ = -1;  // kept open so that the master never reads EIO between gateways
  bool ever_armed_ = false;
  std::uint64_t write_shortfalls_ = 0;
};

}  // namespace wingswarm::sim
