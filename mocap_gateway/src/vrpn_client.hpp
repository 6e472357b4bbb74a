#pragma once
// A VRPN tracker client over TCP only: connect to the server's port, exchange cookies, then read
// the server's descriptions and "vrpn_Tracker Pos_Quat" reports from the stream (no UDP
// description is sent, so the server sends everything on TCP). A closed, silent or corrupt
// connection is closed and opened again every reconnect_interval.

#include <cstdint>
#include <functional>
#include <vector>

#include "clock_mapping.hpp"
#include "gateway_config.hpp"
#include "mocap_sink.hpp"
#include "socket.hpp"
#include "vrpn_protocol.hpp"

namespace wingswarm::mocap {

/// What a VrpnClient did, over all its connections.
struct VrpnCounters {
  std::uint64_t connections = 0;        ///< connections established
  std::uint64_t connect_failures = 0;
  std::uint64_t bad_cookies = 0;        ///< peers that were not VRPN (closed)
  std::uint64_t bad_lengths = 0;        ///< corrupt framing (closed)
  std::uint64_t remote_closes = 0;      ///< server closed or sent DISCONNECT
  std::uint64_t idle_timeouts = 0;      ///< silent connections closed
  std::uint64_t bytes = 0;
  vrpn::StreamCounters stream;          ///< summed over connections
};

/// One VRPN connection (reopened as needed), driven by poll() from the gateway's thread.
class VrpnClient {
 public:
  /// @param clock the swarm clock [s].
  VrpnClient(const VrpnSettings& settings, std::function<double()> clock);

  /// Waits at most `timeout` [s], then connects, reads and parses whatever is due.
  void poll(double timeout, MocapSink& sink);

  bool connected() const noexcept { return state_ == State::kConnected; }
  /// Swarm time of the last pose received [s] (0 before the first).
  double last_pose_receipt() const noexcept { return last_pose_receipt_; }
  /// Counters, including the current connection's stream counters.
  VrpnCounters counters() const;

 private:
  enum class State { kIdle, kConnecting, kConnected };
  void start_connect(double now);
  void finish_connect(double now, MocapSink& sink);
  void read(double now, MocapSink& sink);
  void close(double now);
  /// A failed connection attempt: counted; logged when its reason differs from the last one's.
  void connect_failed(double now, int error);

  VrpnSettings settings_;
  std::function<double()> clock_;
  Endpoint server_;
  State state_ = State::kIdle;
  FileDescriptor fd_;
  double state_since_ = -1e300;   // time of the last state change [s]
  double last_bytes_ = 0.0;       // time bytes last arrived [s]
  double last_pose_receipt_ = 0.0;
  vrpn::StreamParser parser_;
  ServerClockMapping clock_mapping_;
  VrpnCounters counters_;
  // errno of the last failed attempt, or minus the StreamStatus that closed the last
  // connection; 0 once poses arrive.
  int last_failure_ = 0;
  std::vector<std::uint8_t> buffer_;
  std::vector<vrpn::TrackerPose> poses_;
};

}  // namespace wingswarm::mocap
