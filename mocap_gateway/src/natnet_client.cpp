#include "natnet_client.hpp"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <utility>

namespace wingswarm::mocap {

namespace {

std::string dotted(const std::array<std::uint8_t, 4>& a) {
  return std::to_string(a[0]) + "." + std::to_string(a[1]) + "." + std::to_string(a[2]) + "." +
         std::to_string(a[3]);
}

}  // namespace

NatNetClient::NatNetClient(const NatNetSettings& settings, std::function<double()> clock)
    : settings_(settings),
      clock_(std::move(clock)),
      server_{settings.server_address, settings.command_port},
      command_socket_(Endpoint{settings.local_address, 0}),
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

void NatNetClient::send_due(double now) {
  const bool connected = server_info_.has_value() &&
                         (now - std::max(last_frame_receipt_, connected_at_) <=
                          settings_.reconnect_timeout);
  if (!connected) {
    if (now - last_connect_sent_ >= settings_.reconnect_timeout) {
      if (server_info_ && !reconnecting_) {
        spdlog::warn("natnet: no frames from {}: reconnecting", server_.to_string());
      }
      reconnecting_ = true;
      command_socket_.send_to(natnet::encode_request(natnet::MessageId::kConnect), server_);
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
}

void NatNetClient::receive_all(UdpSocket& socket, MocapSink& sink) {
  // Bounded: a flood cannot starve the watchdog for more than this many datagrams.
  for (int i = 0; i < 256; ++i) {
    Endpoint from;
    bool truncated = false;
    const auto n = socket.receive(buffer_, from, truncated);
    if (!n) return;
    ++counters_.packets;
    if (from.address != server_.address) {
      ++counters_.foreign;
      continue;
    }
    if (truncated || *n > natnet::kMaxPacketBytes) {
      ++counters_.oversized;
      ++counters_.dropped;
      continue;
    }
    handle(std::span<const std::uint8_t>(buffer_.data(), *n), sink);
  }
}

void NatNetClient::drop(natnet::ParseError e) {
  ++counters_.dropped;
  ++counters_.dropped_by_error.at(static_cast<std::size_t>(e));
}

void NatNetClient::handle(std::span<const std::uint8_t> datagram, MocapSink& sink) {
  const double receipt = clock_();
  natnet::Packet packet;
  if (const auto e = natnet::split_packet(datagram, packet); e != natnet::ParseError::kNone) {
    drop(e);
    return;
  }
  switch (static_cast<natnet::MessageId>(packet.id)) {
    case natnet::MessageId::kServerInfo: {
      natnet::ServerInfo info;
      if (const auto e = natnet::parse_server_info(packet.payload, info);
          e != natnet::ParseError::kNone) {
        drop(e);
        return;
      }
      handle_server_info(info, sink);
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
      have_model_definitions_ = true;
      spdlog::info("natnet: {} rigid-body definitions", names.size());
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
    default:
      ++counters_.other_messages;
      return;
  }
}

void NatNetClient::handle_server_info(const natnet::ServerInfo& info, MocapSink& sink) {
  ++counters_.server_infos;
  const auto& v = info.natnet_version;
  spdlog::info("natnet: server '{}' NatNet {}.{}.{}.{}, clock {} Hz, data port {}, {}",
               info.application_name, v.major, v.minor, v.build, v.revision,
               info.clock_frequency, info.data_port,
               info.multicast ? "multicast " + dotted(info.multicast_group) : "unicast");
  if (!v.at_least(3, 0)) spdlog::error("natnet: NatNet {}.{} is older than 3.0: frames will be dropped", v.major, v.minor);
  server_info_ = info;
  reconnecting_ = false;
  connected_at_ = clock_();
  have_model_definitions_ = false;
  last_modeldef_request_ = -1e300;
  clock_mapping_.reset();
  if (settings_.multicast) {
    const std::string group =
        settings_.multicast_group.empty() ? dotted(info.multicast_group) : settings_.multicast_group;
    const std::uint16_t port = settings_.data_port != 0 ? settings_.data_port : info.data_port;
    if (!data_socket_ || group != data_group_ || port != data_port_) {
      try {
        auto socket = std::make_unique<UdpSocket>(Endpoint{"0.0.0.0", port}, true);
        socket->join_multicast(group, settings_.local_address);
        data_socket_ = std::move(socket);
        data_group_ = group;
        data_port_ = port;
      } catch (const std::exception& e) {
        spdlog::error("natnet: cannot receive multicast {}:{}: {}", group, port, e.what());
      }
    }
  }
  sink.on_source_restart();
  send_due(connected_at_);
}

void NatNetClient::handle_frame(const natnet::FrameOfData& frame, double receipt,
                                MocapSink& sink) {
  const double frequency = static_cast<double>(server_info_->clock_frequency);
  double source_time = frame.timestamp;
  double transmit = frame.timestamp;
  if (frequency > 0.0 && frame.camera_mid_exposure != 0 &&
      frame.transmit >= frame.camera_mid_exposure) {
    // Mid-exposure is when the pose was true; transmit minus it is the server's own latency.
    source_time = static_cast<double>(frame.camera_mid_exposure) / frequency;
    transmit = static_cast<double>(frame.transmit) / frequency;
  }
  clock_mapping_.update(transmit, receipt);
  last_frame_receipt_ = receipt;
  RigidBodyObservation body;
  body.frame_number = static_cast<std::uint32_t>(frame.frame_number);
  body.source_time = source_time;
  body.stamp = clock_mapping_.to_swarm(source_time);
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
