#include "lab_io.hpp"

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "natnet_encoder.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::sim {

namespace fs = std::filesystem;
namespace natnet = mocap::natnet;

LabSettings load_lab_settings(const std::string& path) {
  const core::ConfigNode root = core::ConfigNode::load_file(path);
  root.expect_only({"natnet", "relays", "launch_hold", "prelaunch"});
  LabSettings s;
  s.file = fs::absolute(path).string();
  if (root.has("natnet")) {
    const core::ConfigNode n = root["natnet"];
    n.expect_only({"address", "command_port", "multicast", "multicast_group", "data_port",
                   "version", "clock_frequency"});
    s.natnet.address = n.string_or("address", s.natnet.address);
    s.natnet.command_port = static_cast<std::uint16_t>(
        n.integer_in_or("command_port", 1, 65535, s.natnet.command_port));
    s.natnet.multicast = n.boolean_or("multicast", s.natnet.multicast);
    s.natnet.multicast_group = n.string_or("multicast_group", s.natnet.multicast_group);
    unsigned a = 0, b = 0, c = 0, d = 0;
    char tail = 0;
    if (std::sscanf(s.natnet.multicast_group.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) !=
            4 ||
        a < 224 || a > 239 || b > 255 || c > 255 || d > 255) {
      n["multicast_group"].fail("expected an IPv4 multicast group, 224.0.0.0 to 239.255.255.255");
    }
    s.natnet.data_port =
        static_cast<std::uint16_t>(n.integer_in_or("data_port", 1, 65535, s.natnet.data_port));
    if (n.has("version")) {
      const std::string v = n.string("version");
      unsigned major = 0, minor = 0;
      char rest = 0;
      if (std::sscanf(v.c_str(), "%u.%u%c", &major, &minor, &rest) != 2 || major < 3 || major > 4 ||
          minor > 9) {
        n["version"].fail("expected a NatNet version 3.0 to 4.9 (e.g. 3.0, 4.1)");
      }
      s.natnet.version = {static_cast<std::uint8_t>(major), static_cast<std::uint8_t>(minor), 0, 0};
    }
    s.natnet.clock_frequency = static_cast<std::uint64_t>(n.number_in_or(
        "clock_frequency", 1e3, 1e10, static_cast<double>(s.natnet.clock_frequency)));
  }
  s.launch_hold = root.number_in_or("launch_hold", 0.0, 10.0, s.launch_hold);
  s.prelaunch = root.number_in_or("prelaunch", 0.0, 60.0, s.prelaunch);
  const core::ConfigNode relays = root["relays"];
  if (!relays.is_sequence() || relays.size() == 0) relays.fail("expected a list of relays");
  for (std::size_t i = 0; i < relays.size(); ++i) {
    const core::ConfigNode r = relays.at(i);
    r.expect_only({"plane", "rc_gateway"});
    LabSettings::Relay relay;
    relay.plane = static_cast<core::AgentId>(r.integer_in_or("plane", 1, 1000, 0));
    if (relay.plane == 0) r["plane"].fail("expected the plane's id, 1 or more");
    const fs::path config = r.string("rc_gateway");
    relay.rc_gateway = (config.is_absolute() ? config : fs::path(s.file).parent_path() / config)
                           .lexically_normal()
                           .string();
    if (!fs::is_regular_file(relay.rc_gateway)) r["rc_gateway"].fail("no such file");
    for (const auto& other : s.relays) {
      if (other.plane == relay.plane) r["plane"].fail("a second relay for this plane");
    }
    s.relays.push_back(relay);
  }
  return s;
}

natnet::RigidBodyPose motive_rigid_body(std::int32_t id, const Eigen::Vector3d& p_W,
                                        const Eigen::Matrix3d& R_WB, bool tracked) {
  natnet::RigidBodyPose b;
  b.id = id;
  b.mean_error = 2e-4F;
  if (!tracked) return b;  // Motive sends zeros for an untracked body, its params bit cleared
  Eigen::Matrix3d R_MW;
  // clang-format off
  R_MW << 1, 0, 0,
          0, 0, 1,
          0, -1, 0;
  // clang-format on
  const Eigen::Vector3d p_M = R_MW * p_W;
  const Eigen::Quaterniond q_MR(R_MW * R_WB * R_MW.transpose());
  b.position = {static_cast<float>(p_M.x()), static_cast<float>(p_M.y()),
                static_cast<float>(p_M.z())};
  b.quaternion = {static_cast<float>(q_MR.x()), static_cast<float>(q_MR.y()),
                  static_cast<float>(q_MR.z()), static_cast<float>(q_MR.w())};
  b.params = natnet::kRigidBodyTrackingValid;
  return b;
}

// ---------------------------------------------------------------------------------------------
MotiveServer::MotiveServer(const LabSettings::NatNet& settings,
                           std::vector<natnet::RigidBodyDescription> bodies,
                           std::function<double()> clock)
    : settings_(settings),
      bodies_(std::move(bodies)),
      clock_(std::move(clock)),
      command_([&] {
        try {
          return mocap::UdpSocket(mocap::Endpoint{settings.address, settings.command_port}, true);
        } catch (const std::system_error& e) {
          throw std::system_error(e.code(), "natnet.address / natnet.command_port: cannot bind " +
                                                settings.address + ":" +
                                                std::to_string(settings.command_port));
        }
      }()),
      buffer_(natnet::kMaxPacketBytes + 1) {
  command_port_ = command_.local_endpoint().port;
  if (settings.multicast) {
    data_ = std::make_unique<mocap::UdpSocket>(mocap::Endpoint{settings.address, 0});
    data_->set_multicast_interface(settings.address);
  }
  started_ = clock_();
}

std::uint64_t MotiveServer::ticks(double server_seconds) const {
  return static_cast<std::uint64_t>(
      std::llround(std::max(0.0, server_seconds) * static_cast<double>(settings_.clock_frequency)));
}

void MotiveServer::restart() {
  clients_.clear();
  started_ = clock_();
  next_frame_ = 0;
  ++counters_.restarts;
}

void MotiveServer::poll() {
  // Bounded: a flood of datagrams cannot stall the world's step for long.
  for (int i = 0; i < 64; ++i) {
    mocap::Endpoint from;
    bool truncated = false;
    const auto n = command_.receive(buffer_, from, truncated);
    if (!n) return;
    if (truncated) {
      ++counters_.malformed;
      continue;
    }
    answer(std::span<const std::uint8_t>(buffer_.data(), *n), from);
  }
}

void MotiveServer::answer(std::span<const std::uint8_t> datagram, const mocap::Endpoint& from) {
  natnet::Packet packet;
  if (natnet::split_packet(datagram, packet) != natnet::ParseError::kNone) {
    ++counters_.malformed;
    return;
  }
  const auto id = static_cast<natnet::MessageId>(packet.id);
  const auto remember = [&] {
    if (std::find(clients_.begin(), clients_.end(), from) == clients_.end() &&
        clients_.size() < 16) {
      clients_.push_back(from);
    }
  };
  switch (id) {
    case natnet::MessageId::kConnect:
    case natnet::MessageId::kDiscovery: {
      // The SDK's 264-byte hello, or a bare header (older clients): both are answered.
      natnet::ClientHello hello;
      if (!packet.payload.empty() &&
          natnet::parse_client_hello(packet.payload, hello) != natnet::ParseError::kNone) {
        ++counters_.malformed;
        return;
      }
      if (id == natnet::MessageId::kConnect) remember();
      command_.send_to(
          natnet::encode_server_info(natnet::make_server_info(
              "Motive (wingswarm simulated lab)", settings_.version, settings_.clock_frequency,
              settings_.data_port, settings_.multicast, settings_.multicast_group)),
          from);
      ++counters_.connects;
      return;
    }
    case natnet::MessageId::kKeepAlive:
      remember();
      ++counters_.keepalives;
      return;
    case natnet::MessageId::kRequestModelDef:
      command_.send_to(natnet::encode_model_definitions(bodies_, settings_.version), from);
      ++counters_.model_requests;
      return;
    case natnet::MessageId::kEchoRequest: {
      if (packet.payload.size() != natnet::kEchoRequestBytes) {
        ++counters_.malformed;
        return;
      }
      std::uint64_t request = 0;
      std::memcpy(&request, packet.payload.data(), sizeof request);
      command_.send_to(natnet::encode_echo_response(request, ticks(server_time(clock_()))), from);
      ++counters_.echoes;
      return;
    }
    default:
      ++counters_.unrecognized;
      command_.send_to(natnet::encode_request(natnet::MessageId::kUnrecognizedRequest), from);
      return;
  }
}

std::int32_t MotiveServer::send_frame(double t_true,
                                      const std::vector<natnet::RigidBodyPose>& bodies) {
  natnet::FrameContent f;
  f.frame_number = next_frame_++;
  f.rigid_bodies = bodies;
  const double exposure = server_time(t_true);
  f.timestamp = exposure;
  f.mid_exposure = ticks(exposure);
  f.data_received = f.mid_exposure;
  f.transmit = ticks(server_time(clock_()));
  const std::vector<std::uint8_t> bytes = natnet::encode_frame(f, settings_.version);
  if (data_) {
    data_->send_to(bytes, mocap::Endpoint{settings_.multicast_group, settings_.data_port});
  } else {
    for (const mocap::Endpoint& to : clients_) command_.send_to(bytes, to);
  }
  ++counters_.frames;
  return f.frame_number;
}

// ---------------------------------------------------------------------------------------------
rc::RelaySettings RelayLink::relay_settings(const rc::ChannelMap& map,
                                            const rc::FailsafePolicy& policy) {
  // The relay's relay_config.h must match the gateway's calibration (rc_calibrate show): the
  // simulated relay is built from that calibration, as the real one is.
  rc::RelaySettings s{};
  s.rules = map.rules();
  s.policy = policy;
  for (std::size_t i = 0; i < rc::kMaxChannels; ++i) {
    s.failsafe_pulses[i] = i < map.count() ? map.failsafe()[i] : 1500;
    s.safe_min[i] = i < map.count() ? map.calibration().channels[i].safe_min_us : 1000;
    s.safe_max[i] = i < map.count() ? map.calibration().channels[i].safe_max_us : 2000;
  }
  if (!rc::relay_settings_valid(s)) {
    throw std::invalid_argument(
        "the relay cannot be built from this calibration (channel count, "
        "arm channel, failsafe pulses inside the safe ranges)");
  }
  return s;
}

RelayLink::RelayLink(core::AgentId plane, const std::string& link_path,
                     const rc::Calibration& calibration, const rc::FailsafePolicy& policy)
    : plane_(plane),
      link_path_(link_path),
      map_(calibration),
      relay_(relay_settings(map_, policy)) {
  char name[128] = {};
  if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0) {
    throw std::runtime_error("relay of plane " + std::to_string(plane) +
                             ": cannot open a pseudo-terminal: " + std::strerror(errno));
  }
  // Raw from the start: no echo of the gateway's bytes back to it before it sets the line up.
  termios tio{};
  if (::tcgetattr(slave_, &tio) == 0) {
    ::cfmakeraw(&tio);
    ::tcsetattr(slave_, TCSANOW, &tio);
  }
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  ::fcntl(master_, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave_, F_SETFD, FD_CLOEXEC);
  std::error_code ec;
  fs::create_directories(fs::path(link_path).parent_path(), ec);
  fs::remove(link_path, ec);
  fs::create_symlink(name, link_path, ec);
  if (ec) {
    ::close(master_);
    ::close(slave_);
    throw std::runtime_error("relay of plane " + std::to_string(plane) + ": cannot link " +
                             link_path + " to " + name + ": " + ec.message());
  }
}

RelayLink::~RelayLink() {
  close();
  std::error_code ec;
  fs::remove(link_path_, ec);
}

void RelayLink::close() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
}

std::vector<RelayFrame> RelayLink::poll(std::uint32_t now_us) {
  std::vector<RelayFrame> frames;
  if (master_ >= 0) {
    std::uint8_t buffer[512];
    for (int reads = 0; reads < 16; ++reads) {
      const ssize_t n = ::read(master_, buffer, sizeof buffer);
      if (n <= 0) break;  // nothing queued (EAGAIN), or no gateway on the line (EIO)
      for (ssize_t i = 0; i < n; ++i) {
        const std::uint32_t applied = relay_.stats().frames_applied;
        relay_.receive(buffer[i], now_us);
        if (relay_.stats().frames_applied != applied) {
          RelayFrame f;
          f.state = relay_.state();
          f.count = relay_.count();
          std::copy(relay_.channels(), relay_.channels() + relay_.count(), f.pulses);
          frames.push_back(f);
        }
      }
    }
    std::uint8_t ack[64];
    std::size_t n = 0;
    while (n < sizeof ack && relay_.take_tx_byte(&ack[n])) ++n;
    if (n > 0) {
      const ssize_t w = ::write(master_, ack, n);
      if (w < static_cast<ssize_t>(n)) ++write_shortfalls_;
    }
  }
  relay_.update(now_us);
  if (relay_.state() == rc::LinkState::kArmed) ever_armed_ = true;
  return frames;
}

core::ActuatorCommand RelayLink::output() const {
  core::ActuatorCommand c = map_.command(relay_.channels());
  c.agent_id = plane_;
  return c;
}

}  // namespace wingswarm::sim
