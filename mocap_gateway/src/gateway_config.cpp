#include "gateway_config.hpp"

#include <arpa/inet.h>

#include <cstdio>

namespace wingswarm::mocap {

namespace {

std::uint16_t port_or(const core::ConfigNode& n, const std::string& key, int lo, int fallback) {
  return static_cast<std::uint16_t>(n.integer_in_or(key, lo, 65535, fallback));
}

std::string ipv4_or(const core::ConfigNode& n, const std::string& key, const std::string& fallback,
                    bool allow_empty = false) {
  const std::string s = n.string_or(key, fallback);
  if (allow_empty && s.empty()) return s;
  in_addr addr{};
  if (inet_pton(AF_INET, s.c_str(), &addr) != 1) n[key].fail("not an IPv4 address");
  return s;
}

// "auto", or a version "3.0", "4.1" or "4.1.0.0" (3.0 and later).
natnet::Version natnet_version_or(const core::ConfigNode& n, const std::string& key) {
  const std::string text = n.string_or(key, "auto");
  if (text == "auto") return {};
  int part[4] = {0, 0, 0, 0};
  char tail = 0;
  const int read = std::sscanf(text.c_str(), "%d.%d.%d.%d%c", &part[0], &part[1], &part[2],
                               &part[3], &tail);
  bool ok = (read == 2 || read == 4) && part[0] >= 3 && part[0] <= 255;
  for (int p : part) ok = ok && p >= 0 && p <= 255;
  if (!ok) n[key].fail("expected auto or a NatNet version 3.0 or later (e.g. 3.0, 4.1, 4.1.0.0)");
  return {static_cast<std::uint8_t>(part[0]), static_cast<std::uint8_t>(part[1]),
          static_cast<std::uint8_t>(part[2]), static_cast<std::uint8_t>(part[3])};
}

NatNetSettings load_natnet(const core::ConfigNode& n) {
  n.expect_only({"server_address", "command_port", "local_address", "multicast",
                 "multicast_group", "data_port", "keepalive_interval", "reconnect_timeout",
                 "discovery_address", "version", "echo_interval"});
  NatNetSettings s;
  s.server_address = n.string_or("server_address", s.server_address) == "auto"
                         ? std::string("auto")
                         : ipv4_or(n, "server_address", s.server_address);
  s.discovery_address = ipv4_or(n, "discovery_address", s.discovery_address);
  s.version = natnet_version_or(n, "version");
  s.echo_interval = n.number_in_or("echo_interval", 0.0, 60.0, s.echo_interval);
  if (s.echo_interval > 0.0 && s.echo_interval < 0.01) {
    n["echo_interval"].fail("expected 0 (no echo) or at least 0.01 s");
  }
  s.command_port = port_or(n, "command_port", 1, s.command_port);
  s.local_address = ipv4_or(n, "local_address", s.local_address);
  s.multicast = n.boolean_or("multicast", s.multicast);
  s.multicast_group = ipv4_or(n, "multicast_group", s.multicast_group, true);
  if (!s.multicast_group.empty()) {
    in_addr addr{};
    inet_pton(AF_INET, s.multicast_group.c_str(), &addr);
    if (!IN_MULTICAST(ntohl(addr.s_addr))) n["multicast_group"].fail("not a multicast group");
  }
  s.data_port = port_or(n, "data_port", 0, s.data_port);
  s.keepalive_interval = n.number_in_or("keepalive_interval", 0.01, 60.0, s.keepalive_interval);
  s.reconnect_timeout = n.number_in_or("reconnect_timeout", 0.05, 60.0, s.reconnect_timeout);
  return s;
}

VrpnSettings load_vrpn(const core::ConfigNode& n) {
  n.expect_only({"server_address", "port", "connect_timeout", "reconnect_interval",
                 "idle_timeout", "stamp", "clock_offset"});
  VrpnSettings s;
  s.server_address = ipv4_or(n, "server_address", s.server_address);
  s.port = port_or(n, "port", 1, s.port);
  s.connect_timeout = n.number_in_or("connect_timeout", 0.01, 60.0, s.connect_timeout);
  s.reconnect_interval = n.number_in_or("reconnect_interval", 0.01, 60.0, s.reconnect_interval);
  s.idle_timeout = n.number_in_or("idle_timeout", 0.05, 600.0, s.idle_timeout);
  const std::string stamp = n.string_or("stamp", "server_clock");
  if (stamp == "server_clock") {
    s.stamp = VrpnStamp::kServerClock;
  } else if (stamp == "receipt_offset") {
    s.stamp = VrpnStamp::kReceiptOffset;
  } else {
    n["stamp"].fail("expected server_clock or receipt_offset");
  }
  s.clock_offset = n.number_in_or("clock_offset", -1e6, 1e6, s.clock_offset);
  return s;
}

AxesSettings load_axes(const core::ConfigNode& n) {
  n.expect_only({"up", "world_yaw", "origin"});
  AxesSettings s;
  const std::string up = n.string_or("up", "y");
  if (up == "y") {
    s.up = UpAxis::kY;
  } else if (up == "z") {
    s.up = UpAxis::kZ;
  } else {
    n["up"].fail("expected y (Motive's default) or z");
  }
  s.world_yaw = n.number_in_or("world_yaw", -7.0, 7.0, s.world_yaw);
  if (n.has("origin")) s.origin = n.vector("origin", 3);
  return s;
}

EstimatorSettings load_estimator(const core::ConfigNode& n) {
  n.expect_only({"max_speed", "max_rate", "jump_margin", "angle_margin", "max_rejections",
                 "max_frame_gap", "velocity_cutoff"});
  EstimatorSettings s;
  s.max_speed = n.number_in_or("max_speed", 0.1, 1000.0, s.max_speed);
  s.max_rate = n.number_in_or("max_rate", 0.1, 1000.0, s.max_rate);
  s.jump_margin = n.number_in_or("jump_margin", 0.0, 10.0, s.jump_margin);
  s.angle_margin = n.number_in_or("angle_margin", 0.0, 3.2, s.angle_margin);
  s.max_rejections = n.integer_in_or("max_rejections", 0, 100000, s.max_rejections);
  s.max_frame_gap = n.number_in_or("max_frame_gap", 1e-3, 10.0, s.max_frame_gap);
  s.velocity_cutoff = n.number_in_or("velocity_cutoff", 0.0, 1000.0, s.velocity_cutoff);
  return s;
}

DdsSettings load_dds(const core::ConfigNode& n) {
  n.expect_only({"domain_id", "qos_file", "udp_only", "participant_name"});
  DdsSettings s;
  s.domain_id = n.integer_in_or("domain_id", 0, 232, s.domain_id);
  s.qos_file = n.string_or("qos_file", s.qos_file);
  s.udp_only = n.boolean_or("udp_only", s.udp_only);
  s.participant_name = n.string_or("participant_name", s.participant_name);
  return s;
}

PlaneBinding load_plane(const core::ConfigNode& n, SourceKind source) {
  n.expect_only({"agent_id", "rigid_body", "rigid_body_id", "sensor", "body_rpy_offset"});
  PlaneBinding p;
  if (!n.has("agent_id")) n.fail("missing agent_id");
  p.agent_id = static_cast<core::AgentId>(n.integer_in_or("agent_id", 0, 1 << 30, 0));
  p.rigid_body_name = n.string_or("rigid_body", "");
  // A VRPN device "Plane1@host" names the sender "Plane1" on the wire.
  if (const auto at = p.rigid_body_name.find('@'); at != std::string::npos) {
    p.rigid_body_name.resize(at);
  }
  if (n.has("rigid_body_id")) {
    if (source == SourceKind::kVrpn) n["rigid_body_id"].fail("VRPN binds by rigid_body name");
    p.rigid_body_id = n.integer_in_or("rigid_body_id", 0, 1 << 30, 0);
  }
  if (p.rigid_body_name.empty() && !p.rigid_body_id) {
    n.fail(source == SourceKind::kVrpn ? "needs rigid_body (the VRPN sender name)"
                                       : "needs rigid_body (name) or rigid_body_id");
  }
  p.sensor = n.integer_in_or("sensor", 0, 1 << 20, 0);
  if (n.has("body_rpy_offset")) p.body_rpy_offset = n.vector("body_rpy_offset", 3);
  return p;
}

}  // namespace

GatewayConfig load_gateway_config(const core::ConfigNode& root) {
  root.expect_only({"source", "natnet", "vrpn", "axes", "frame_rate", "silence_periods",
                    "estimator", "dds", "planes"});
  GatewayConfig c;
  const std::string source = root.string("source");
  if (source == "natnet") {
    c.source = SourceKind::kNatNet;
  } else if (source == "vrpn") {
    c.source = SourceKind::kVrpn;
  } else {
    root["source"].fail("expected natnet or vrpn");
  }
  if (root.has("natnet")) c.natnet = load_natnet(root["natnet"]);
  if (root.has("vrpn")) c.vrpn = load_vrpn(root["vrpn"]);
  if (root.has("axes")) c.axes = load_axes(root["axes"]);
  c.frame_rate = root.number_in_or("frame_rate", 1.0, 2000.0, c.frame_rate);
  c.silence_periods = root.number_in_or("silence_periods", 1.0, 100.0, c.silence_periods);
  if (root.has("estimator")) c.estimator = load_estimator(root["estimator"]);
  if (root.has("dds")) c.dds = load_dds(root["dds"]);
  const auto planes = root["planes"];
  if (!planes.is_sequence() || planes.size() == 0) planes.fail("expected a non-empty list");
  for (std::size_t i = 0; i < planes.size(); ++i) c.planes.push_back(load_plane(planes.at(i), c.source));
  // Duplicates are caught here so that the error names the file.
  try {
    PlaneTrackers check(c.planes, c.axes.conversion(), c.estimator);
  } catch (const std::invalid_argument& e) {
    planes.fail(e.what());
  }
  return c;
}

}  // namespace wingswarm::mocap
