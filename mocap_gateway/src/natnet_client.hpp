#pragma once
// A NatNet client over UDP, speaking as the SDK's NatNetLib does. With `server_address: auto` it
// first broadcasts DISCOVERY to the command port and takes the server that answers with
// SERVERINFO. It sends CONNECT (the 264-byte payload: name, application and NatNet version) to
// the server's command port; SERVERINFO gives the protocol version, the clock rate and the data
// port and group; frames then arrive by multicast (the client joins the group) or by unicast
// (on the command socket, kept alive with KEEPALIVE). Silence longer than reconnect_timeout
// sends CONNECT again, so a restarted server is picked up; a server that answers but streams
// nothing is reported once and is not a restart.
//
// What is believed: SERVERINFO only in answer to our CONNECT or DISCOVERY, ECHORESPONSE only to
// a request awaiting it, frames only on the stream's time base (frame_timeline.hpp). Stamps: the
// camera mid-exposure time mapped onto the swarm clock by the smallest receipt-transmit offset
// (clock_mapping.hpp), moved with the clocks' drift that the echo measures (echo_clock.hpp).

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "clock_mapping.hpp"
#include "echo_clock.hpp"
#include "frame_timeline.hpp"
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
  std::uint64_t server_infos = 0;     ///< SERVERINFO answers taken
  std::uint64_t unsolicited = 0;      ///< SERVERINFO nobody asked for (dropped)
  std::uint64_t model_definitions = 0;
  std::uint64_t connects_sent = 0;
  std::uint64_t discoveries_sent = 0;
  std::uint64_t keepalives_sent = 0;
  std::uint64_t echo_unknown = 0;     ///< ECHORESPONSE to no request awaiting one (dropped)
  std::uint64_t latency_outliers = 0; ///< frames whose transmit tick is implausible (not used)
};

/// One NatNet connection, driven by poll() from the gateway's thread.
class NatNetClient {
 public:
  /// @param clock the swarm clock [s].
  /// @throws std::system_error naming the config key if the socket cannot be made.
  NatNetClient(const NatNetSettings& settings, std::function<double()> clock);

  /// Waits at most `timeout` [s] for packets, handles every queued packet (calling `sink`), and
  /// sends DISCOVERY, CONNECT, KEEPALIVE, ECHOREQUEST and REQUEST_MODELDEF when due.
  void poll(double timeout, MocapSink& sink);

  /// SERVERINFO received and a frame within reconnect_timeout.
  bool streaming() const noexcept;
  /// Swarm time of the last frame's receipt [s] (0 before the first).
  double last_frame_receipt() const noexcept { return last_frame_receipt_; }
  const NatNetCounters& counters() const noexcept { return counters_; }
  const FrameTimelineCounters& timeline() const noexcept { return timeline_.counters(); }
  const EchoClock& echo() const noexcept { return echo_; }
  /// Swarm minus server time used for the latest frame's stamp [s].
  double clock_offset() const noexcept { return clock_offset_; }
  const std::optional<natnet::ServerInfo>& server_info() const noexcept { return server_info_; }
  /// The server's command endpoint (address 0.0.0.0 while `auto` has found none).
  const Endpoint& server() const noexcept { return server_; }
  /// Local endpoint of the command socket (where unicast frames arrive).
  Endpoint command_endpoint() const { return command_socket_.local_endpoint(); }

 private:
  void send_due(double now);
  void send_hello(natnet::MessageId id, const Endpoint& to);
  void receive_all(UdpSocket& socket, MocapSink& sink);
  void handle(std::span<const std::uint8_t> datagram, const Endpoint& from, MocapSink& sink);
  void handle_server_info(const natnet::ServerInfo& info, const Endpoint& from, MocapSink& sink);
  void handle_frame(const natnet::FrameOfData& frame, double receipt, MocapSink& sink);
  void join_data_stream(const natnet::ServerInfo& info);
  void drop(natnet::ParseError e);
  bool found() const noexcept { return !settings_.discover() || discovered_; }

  NatNetSettings settings_;
  std::function<double()> clock_;
  Endpoint server_;
  bool discovered_ = false;
  UdpSocket command_socket_;
  std::unique_ptr<UdpSocket> data_socket_;
  std::string data_group_;
  std::uint16_t data_port_ = 0;
  std::optional<natnet::ServerInfo> server_info_;
  std::optional<natnet::Version> detected_version_;  // from any SERVERINFO taken
  bool awaiting_server_info_ = false;  // a CONNECT or DISCOVERY is unanswered
  bool have_model_definitions_ = false;
  std::uint64_t frames_since_connect_ = 0;
  bool silence_reported_ = false;      // "answers but sends no frames" logged
  ServerClockMapping clock_mapping_;
  EchoClock echo_;
  FrameTimeline timeline_;
  double clock_offset_ = 0.0;
  NatNetCounters counters_;
  double last_frame_receipt_ = 0.0;
  double last_connect_sent_ = -1e300;
  double last_keepalive_sent_ = -1e300;
  double last_modeldef_request_ = -1e300;
  double last_echo_sent_ = -1e300;
  double connected_at_ = 0.0;
  std::vector<std::uint8_t> buffer_;
  natnet::FrameOfData frame_;  // reused between frames
};

}  // namespace wingswarm::mocap
