#pragma once
// A NatNet client over UDP: CONNECT to the server's command port, SERVERINFO gives the protocol
// version, the clock rate and the data port and group; frames then arrive by multicast (the
// client joins the group) or by unicast (on the command socket, kept alive with KEEPALIVE).
// Silence longer than reconnect_timeout sends CONNECT again, so a restarted server is picked up.
// Frame stamps: the camera mid-exposure time mapped onto the swarm clock (clock_mapping.hpp).

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "clock_mapping.hpp"
#include "gateway_config.hpp"
#include "mocap_sink.hpp"
#include "natnet_protocol.hpp"
#include "socket.hpp"

namespace wingswarm::mocap {

/// What a NatNetClient received and dropped.
struct NatNetCounters {
  std::uint64_t packets = 0;          ///< datagrams received
  std::uint64_t frames = 0;           ///< frames parsed
  std::uint64_t dropped = 0;          ///< packets rejected by a parser (by reason below)
  std::array<std::uint64_t, 9> dropped_by_error{};  ///< indexed by natnet::ParseError
  std::uint64_t oversized = 0;        ///< datagrams larger than the receive buffer
  std::uint64_t foreign = 0;          ///< datagrams not from the server's address
  std::uint64_t other_messages = 0;   ///< messages of ids we do not use
  std::uint64_t server_infos = 0;
  std::uint64_t model_definitions = 0;
  std::uint64_t connects_sent = 0;
  std::uint64_t keepalives_sent = 0;
};

/// One NatNet connection, driven by poll() from the gateway's thread.
class NatNetClient {
 public:
  /// @param clock the swarm clock [s]. @throws std::system_error if the socket cannot be made.
  NatNetClient(const NatNetSettings& settings, std::function<double()> clock);

  /// Waits at most `timeout` [s] for packets, handles every queued packet (calling `sink`), and
  /// sends CONNECT, KEEPALIVE and REQUEST_MODELDEF when due.
  void poll(double timeout, MocapSink& sink);

  /// SERVERINFO received and a frame within reconnect_timeout.
  bool streaming() const noexcept;
  /// Swarm time of the last frame's receipt [s] (0 before the first).
  double last_frame_receipt() const noexcept { return last_frame_receipt_; }
  const NatNetCounters& counters() const noexcept { return counters_; }
  const std::optional<natnet::ServerInfo>& server_info() const noexcept { return server_info_; }
  /// Local endpoint of the command socket (where unicast frames arrive).
  Endpoint command_endpoint() const { return command_socket_.local_endpoint(); }

 private:
  void send_due(double now);
  void receive_all(UdpSocket& socket, MocapSink& sink);
  void handle(std::span<const std::uint8_t> datagram, MocapSink& sink);
  void handle_server_info(const natnet::ServerInfo& info, MocapSink& sink);
  void handle_frame(const natnet::FrameOfData& frame, double receipt, MocapSink& sink);
  void drop(natnet::ParseError e);

  NatNetSettings settings_;
  std::function<double()> clock_;
  Endpoint server_;
  UdpSocket command_socket_;
  std::unique_ptr<UdpSocket> data_socket_;
  std::string data_group_;
  std::uint16_t data_port_ = 0;
  std::optional<natnet::ServerInfo> server_info_;
  bool have_model_definitions_ = false;
  bool reconnecting_ = false;
  ServerClockMapping clock_mapping_;
  NatNetCounters counters_;
  double last_frame_receipt_ = 0.0;
  double last_connect_sent_ = -1e300;
  double last_keepalive_sent_ = -1e300;
  double last_modeldef_request_ = -1e300;
  double connected_at_ = 0.0;
  std::vector<std::uint8_t> buffer_;
  natnet::FrameOfData frame_;  // reused between frames
};

}  // namespace wingswarm::mocap
