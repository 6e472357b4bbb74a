#include "natnet_client.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <system_error>
#include <utility>

namespace wingswarm::mocap {

namespace {

std::string dotted(const std::array<std::uint8_t, 4>& a) {
  return std::to_string(a[0]) + "." + std::to_string(a[1]) + "." + std::to_string(a[2]) + "." +
         std::to_string(a[3]);
}

std::string version_text(const natnet::Version& v) {
  return dotted({v.major, v.minor, v.build, v.revision});
}

// The command socket, bound where the config says: a failure names the key to change.
UdpSocket bind_command_socket(const NatNetSettings& s) {
  try {
    UdpSocket socket(Endpoint{s.local_address, 0});
    if (s.discover()) socket.enable_broadcast();
    return socket;
  } catch (const std::system_error& e) {
    throw std::system_error(e.code(), "natnet.local_address: cannot bind the command socket to " +
                                          s.local_address +
                                          " (is it an address of this machine? 0.0.0.0: any)");
  }
}

bool same_server(const natnet::ServerInfo& a, const natnet::ServerInfo& b) {
  return a.application_name == b.application_name && a.natnet_version == b.natnet_version &&
         a.clock_frequency == b.clock_frequency && a.data_port == b.data_port &&
         a.multicast == b.multicast && a.multicast_group == b.multicast_group;
}

// Largest plausible server latency, mid-exposure to transmit [s].
constexpr double kMaxServerLatency = 0.5;
// Largest drift between the clocks believed from the echo [s/s] (quartz clocks: 1e-4).
constexpr double kMaxDrift = 0.01;

}  // namespace

NatNetClient::NatNetClient(const NatNetSettings& settings, std::function<double()> clock)
    : settings_(settings),
      clock_(std::move(clock)),
      server_{settings.discover() ? std::string("0.0.0.0") : settings.server_address,
              settings.command_port},
      command_socket_(bind_command_socket(settings)),
      buffer_(natnet::kMaxPacketBytes + 1) {}

bool NatNetClient::streaming() const noexcept {
  return server_info_.has_value() && clock_() - last_frame_receipt_ <= settings_.reconnect_timeout;
}

void NatNetClient::poll(double timeout, MocapSink& sink) {
  send_due(clock_());
  const std::array<int, 2> fds{command_socket_.fd(), data_socket_ ? data_socket_->fd() : -1};
  std::array<bool, 2> readable{};
  wait_readable(fds, timeout, readable);
  if (readable[0]) receive_all(command_socket_, sink);
  if (readable[1] && data_socket_) receive_all(*data_socket_, sink);
}

void NatNetClient::send_hello(natnet::MessageId id, const Endpoint& to) {
  natnet::ClientHello hello;
  // The version configured, else the server's (a SERVERINFO told it), else the SDK's 3.0.
  if (settings_.version.major != 0) {
    hello.natnet_version = settings_.version;
  } else if (detected_version_) {
    hello.natnet_version = *detected_version_;
  }
  hello.application_version = hello.natnet_version;
  command_socket_.send_to(natnet::encode_client_hello(id, hello), to);
  awaiting_server_info_ = true;
}

void NatNetClient::send_due(double now) {
  if (!found()) {
    if (now - last_connect_sent_ >= settings_.reconnect_timeout) {
      if (counters_.discoveries_sent == 0) {
        spdlog::info("natnet: looking for a server: DISCOVERY to {}:{}",
                     settings_.discovery_address, settings_.command_port);
      }
      send_hello(natnet::MessageId::kDiscovery,
                 Endpoint{settings_.discovery_address, settings_.command_port});
      ++counters_.discoveries_sent;
      last_connect_sent_ = now;
    }
    return;
  }
  const bool connected = server_info_.has_value() &&
                         (now - std::max(last_frame_receipt_, connected_at_) <=
                          settings_.reconnect_timeout);
  if (!connected) {
    if (now - last_connect_sent_ >= settings_.reconnect_timeout) {
      if (server_info_ && frames_since_connect_ > 0) {
        spdlog::warn("natnet: no frames from {} for {:.1f} s: reconnecting", server_.to_string(),
                     settings_.reconnect_timeout);
        frames_since_connect_ = 0;
        silence_reported_ = false;
      }
      send_hello(natnet::MessageId::kConnect, server_);
      ++counters_.connects_sent;
      last_connect_sent_ = now;
    }
    return;
  }
  if (!have_model_definitions_ && now - last_modeldef_request_ >= settings_.reconnect_timeout) {
    command_socket_.send_to(natnet::encode_request(natnet::MessageId::kRequestModelDef), server_);
    last_modeldef_request_ = now;
  }
  if (!settings_.multicast && now - last_keepalive_sent_ >= settings_.keepalive_interval) {
    command_socket_.send_to(natnet::encode_request(natnet::MessageId::kKeepAlive), server_);
    ++counters_.keepalives_sent;
    last_keepalive_sent_ = now;
  }
  if (settings_.echo_interval > 0.0 && now - last_echo_sent_ >= settings_.echo_interval) {
    command_socket_.send_to(natnet::encode_echo_request(echo_.request(now)), server_);
    last_echo_sent_ = now;
  }
}

void NatNetClient::receive_all(UdpSocket& socket, MocapSink& sink) {
  // Bounded: a flood cannot starve the watchdog for more than this many datagrams.
  for (int i = 0; i < 256; ++i) {
    Endpoint from;
    bool truncated = false;
    const auto n = socket.receive(buffer_, from, truncated);
    if (!n) return;
    ++counters_.packets;
    // Before discovery anyone may answer; after it, only the server.
    if (found() && from.address != server_.address) {
      ++counters_.foreign;
      continue;
    }
    if (truncated || *n > natnet::kMaxPacketBytes) {
      ++counters_.oversized;
      ++counters_.dropped;
      continue;
    }
    handle(std::span<const std::uint8_t>(buffer_.data(), *n), from, sink);
  }
}

void NatNetClient::drop(natnet::ParseError e) {
  ++counters_.dropped;
  ++counters_.dropped_by_error.at(static_cast<std::size_t>(e));
}

void NatNetClient::handle(std::span<const std::uint8_t> datagram, const Endpoint& from,
                          MocapSink& sink) {
  const double receipt = clock_();
  natnet::Packet packet;
  if (const auto e = natnet::split_packet(datagram, packet); e != natnet::ParseError::kNone) {
    drop(e);
    return;
  }
  const auto id = static_cast<natnet::MessageId>(packet.id);
  if (!found() && id != natnet::MessageId::kServerInfo) {
    ++counters_.foreign;  // nothing but an answer to DISCOVERY is expected yet
    return;
  }
  switch (id) {
    case natnet::MessageId::kServerInfo: {
      natnet::ServerInfo info;
      if (const auto e = natnet::parse_server_info(packet.payload, info);
          e != natnet::ParseError::kNone) {
        drop(e);
        return;
      }
      if (!awaiting_server_info_) {
        ++counters_.unsolicited;  // a stray or corrupted copy must not restart the stream
        return;
      }
      handle_server_info(info, from, sink);
      return;
    }
    case natnet::MessageId::kModelDef: {
      if (!server_info_) return;  // layout depends on the version: wait for SERVERINFO
      natnet::ModelDefinitions defs;
      if (const auto e = natnet::parse_model_definitions(packet.payload,
                                                         server_info_->natnet_version, defs);
          e != natnet::ParseError::kNone) {
        drop(e);
        return;
      }
      std::map<std::int32_t, std::string> names;
      for (const auto& d : defs.rigid_bodies) names[d.id] = d.name;
      ++counters_.model_definitions;
      if (!have_model_definitions_) spdlog::info("natnet: {} rigid-body definitions", names.size());
      have_model_definitions_ = true;
      sink.on_rigid_body_names(names);
      return;
    }
    case natnet::MessageId::kFrameOfData: {
      if (!server_info_) return;
      if (const auto e = natnet::parse_frame_of_data(packet.payload, server_info_->natnet_version,
                                                     frame_);
          e != natnet::ParseError::kNone) {
        drop(e);
        return;
      }
      ++counters_.frames;
      handle_frame(frame_, receipt, sink);
      return;
    }
    case natnet::MessageId::kEchoResponse: {
      natnet::EchoResponse echo;
      if (const auto e = natnet::parse_echo_response(packet.payload, echo);
          e != natnet::ParseError::kNone) {
        drop(e);
        return;
      }
      const double frequency =
          server_info_ ? static_cast<double>(server_info_->clock_frequency) : 0.0;
      if (frequency <= 0.0 ||
          echo_.answer(echo.request, static_cast<double>(echo.server_ticks) / frequency,
                       receipt) == EchoVerdict::kUnknown) {
        ++counters_.echo_unknown;
      }
      return;
    }
    default:
      ++counters_.other_messages;
      return;
  }
}

void NatNetClient::handle_server_info(const natnet::ServerInfo& info, const Endpoint& from,
                                      MocapSink& sink) {
  awaiting_server_info_ = false;
  detected_version_ = info.natnet_version;
  const auto& v = info.natnet_version;
  if (!found()) {
    // The answer to DISCOVERY: this is the server; now CONNECT to it as the SDK does.
    server_ = from;
    discovered_ = true;
    spdlog::info("natnet: found '{}' (NatNet {}) at {} by discovery", info.application_name,
                 version_text(v), from.to_string());
    last_connect_sent_ = -1e300;
    send_due(clock_());
    return;
  }
  ++counters_.server_infos;
  connected_at_ = clock_();
  if (server_info_ && same_server(*server_info_, info) && frames_since_connect_ == 0) {
    // The same server again, and no frame since it last answered: it answers but does not
    // stream. Not a restart; said once.
    if (!silence_reported_) {
      spdlog::warn("natnet: '{}' at {} answers but sends no frames (streaming off in Motive, or "
                   "frames lost on the way: multicast group, interface, firewall); waiting",
                   info.application_name, server_.to_string());
      silence_reported_ = true;
    }
    return;
  }
  spdlog::info("natnet: server '{}' NatNet {}, clock {} Hz, data port {}, {}",
               info.application_name, version_text(v), info.clock_frequency, info.data_port,
               info.multicast ? "multicast " + dotted(info.multicast_group) : "unicast");
  if (!v.at_least(3, 0)) {
    spdlog::error("natnet: NatNet {}.{} is older than 3.0: frames will be dropped", v.major,
                  v.minor);
  }
  server_info_ = info;
  frames_since_connect_ = 0;
  silence_reported_ = false;
  have_model_definitions_ = false;
  last_modeldef_request_ = -1e300;
  clock_mapping_.reset();
  echo_.reset();
  timeline_.reset();
  if (settings_.multicast) join_data_stream(info);
  sink.on_source_restart();
  send_due(connected_at_);
}

void NatNetClient::join_data_stream(const natnet::ServerInfo& info) {
  const std::string group =
      settings_.multicast_group.empty() ? dotted(info.multicast_group) : settings_.multicast_group;
  const std::uint16_t port = settings_.data_port != 0 ? settings_.data_port : info.data_port;
  if (data_socket_ && group == data_group_ && port == data_port_) return;
  std::unique_ptr<UdpSocket> socket;
  try {
    socket = std::make_unique<UdpSocket>(Endpoint{"0.0.0.0", port}, true);
  } catch (const std::exception& e) {
    spdlog::error("natnet.data_port: cannot bind the data port {} ({}): {}", port,
                  settings_.data_port != 0 ? "configured" : "announced by the server", e.what());
    return;
  }
  try {
    socket->join_multicast(group, settings_.local_address);
  } catch (const std::exception& e) {
    spdlog::error("natnet.local_address / natnet.multicast_group: cannot join {} on {}: {}",
                  group, settings_.local_address, e.what());
    return;
  }
  data_socket_ = std::move(socket);
  data_group_ = group;
  data_port_ = port;
}

void NatNetClient::handle_frame(const natnet::FrameOfData& frame, double receipt,
                                MocapSink& sink) {
  const double frequency = static_cast<double>(server_info_->clock_frequency);
  const bool ticks = frequency > 0.0 && frame.camera_mid_exposure != 0;
  // Mid-exposure is when the pose was true; transmit minus it is the server's own latency.
  const double source_time =
      ticks ? static_cast<double>(frame.camera_mid_exposure) / frequency : frame.timestamp;
  const bool had_base = timeline_.has_base();
  const FrameVerdict verdict = timeline_.check(frame.frame_number, source_time, receipt);
  if (verdict != FrameVerdict::kAccepted && verdict != FrameVerdict::kNewBase) return;
  if (verdict == FrameVerdict::kNewBase && had_base) {
    // The server's clock started over: a new time base for everything downstream.
    clock_mapping_.reset();
    echo_.reset();
    sink.on_source_restart();
  }
  if (frames_since_connect_ == 0 && silence_reported_) spdlog::info("natnet: frames arriving");
  ++frames_since_connect_;
  last_frame_receipt_ = receipt;
  const double line = timeline_.line_time(frame.frame_number);
  {
    // Receipt bound on the offset, with the server's own latency (transmit - mid-exposure)
    // taken out. The echo's drift keeps the bound's minimum right on a server clock that runs
    // slow (its midpoints, good to half a round trip, are less exact than the minimum over many
    // frames on a loaded machine).
    double transmit = line;
    if (ticks && frame.transmit >= frame.camera_mid_exposure &&
        static_cast<double>(frame.transmit - frame.camera_mid_exposure) / frequency <=
            kMaxServerLatency) {
      transmit += static_cast<double>(frame.transmit - frame.camera_mid_exposure) / frequency;
    } else if (ticks) {
      ++counters_.latency_outliers;
    }
    const double drift = echo_.ready() ? std::clamp(echo_.drift(), -kMaxDrift, kMaxDrift) : 0.0;
    clock_mapping_.update(transmit, receipt, drift);
    clock_offset_ = clock_mapping_.offset();
  }
  RigidBodyObservation body;
  body.frame_number = static_cast<std::uint32_t>(frame.frame_number);
  body.source_time = line;
  body.stamp = line + clock_offset_;
  body.receipt = receipt;
  for (const auto& rb : frame.rigid_bodies) {
    body.id = rb.id;
    body.tracked = rb.tracking_valid();
    body.p_M = {rb.position[0], rb.position[1], rb.position[2]};
    body.q_MR = Eigen::Quaterniond(rb.quaternion[3], rb.quaternion[0], rb.quaternion[1],
                                   rb.quaternion[2]);
    sink.on_rigid_body(body);
  }
}

}  // namespace wingswarm::mocap
