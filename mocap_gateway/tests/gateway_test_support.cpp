#include "gateway_test_support.hpp"

#include <gtest/gtest.h>
#include <arpa/inet.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fcntl.h>

#include <fstream>
#include <iterator>
#include <sstream>
#include <numbers>
#include <stdexcept>

#include "natnet_encoder.hpp"
#include "vrpn_protocol.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/dds/conversions.hpp"

extern char** environ;

namespace wingswarm::mocap::testing {

double system_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int test_domain() { return 150 + static_cast<int>(getpid() % 80); }

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

// ---------------------------------------------------------------------------------------------
Eigen::Vector3d Trajectory::p_W(double t) const {
  const double a = omega * t + phase;
  return center + Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), 0.3 * std::sin(1.3 * t));
}

Eigen::Vector3d Trajectory::v_W(double t) const {
  const double a = omega * t + phase;
  return {-radius * omega * std::sin(a), radius * omega * std::cos(a), 0.3 * 1.3 * std::cos(1.3 * t)};
}

Eigen::Vector3d Trajectory::euler(double t) const {
  return {0.4 * std::sin(1.1 * t), 0.2 * std::cos(0.7 * t),
          omega * t + phase + std::numbers::pi / 2};
}

Eigen::Vector3d Trajectory::w_B(double t) const {
  // w_B = T(roll, pitch) d(roll, pitch, yaw)/dt for R_WB = Rz(yaw) Ry(pitch) Rx(roll).
  const Eigen::Vector3d e = euler(t);
  const double rd = 0.44 * std::cos(1.1 * t), pd = -0.14 * std::sin(0.7 * t), yd = omega;
  const double cr = std::cos(e.x()), sr = std::sin(e.x()), cp = std::cos(e.y()), sp = std::sin(e.y());
  return {rd - yd * sp, pd * cr + yd * sr * cp, yd * cr * cp - pd * sr};
}

Eigen::Vector3d to_motive(const Eigen::Vector3d& v) { return {v.x(), v.z(), -v.y()}; }

Eigen::Vector3d natnet_wire_position(const Trajectory& t, double tau) {
  const Eigen::Vector3f f = to_motive(t.p_W(tau)).cast<float>();
  return {static_cast<double>(f.x()), -static_cast<double>(f.z()), static_cast<double>(f.y())};
}

Eigen::Quaterniond motive_attitude(const Eigen::Vector3d& euler_zyx) {
  // R_MR = R_MW R_WB R_WM for a rigid body whose frame was defined along Motive's axes.
  Eigen::Matrix3d R_MW;
  R_MW << 1, 0, 0,
          0, 0, 1,
          0, -1, 0;
  return Eigen::Quaterniond(R_MW * core::rotation_matrix(euler_zyx) * R_MW.transpose());
}

// ---------------------------------------------------------------------------------------------
TestServerBase::TestServerBase(std::vector<TestBody> bodies, double rate, double latency)
    : bodies_(std::move(bodies)),
      rate_(rate),
      latency_(latency),
      start_system_(system_now()),
      start_steady_(std::chrono::steady_clock::now()) {
  for (const auto& b : bodies_) tracked_[b.id] = true;
}

void TestServerBase::set_tracked(std::int32_t id, bool tracked) {
  std::lock_guard<std::mutex> lock(mutex_);
  tracked_[id] = tracked;
}

std::map<std::int32_t, bool> TestServerBase::tracked_now() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return tracked_;
}

std::vector<SentFrame> TestServerBase::frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return frames_;
}

std::optional<SentFrame> TestServerBase::frame(std::uint64_t frame_number) const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = frames_.rbegin(); it != frames_.rend(); ++it) {
    if (it->frame_number == frame_number) return *it;
  }
  return std::nullopt;
}

SteadyTime TestServerBase::due(std::uint64_t k) const {
  return start_steady_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                             std::chrono::duration<double>(static_cast<double>(k) / rate_ + latency_));
}

void TestServerBase::record_body_sent(std::int32_t id, SteadyTime at) {
  std::lock_guard<std::mutex> lock(mutex_);
  body_sends_[id].push_back(at);
}

std::vector<SteadyTime> TestServerBase::body_sends(std::int32_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = body_sends_.find(id);
  return it == body_sends_.end() ? std::vector<SteadyTime>{} : it->second;
}

void TestServerBase::record(const SentFrame& f) {
  std::lock_guard<std::mutex> lock(mutex_);
  frames_.push_back(f);
}

// ---------------------------------------------------------------------------------------------
NatNetTestServer::NatNetTestServer(const NatNetServerOptions& options, std::vector<TestBody> bodies)
    : TestServerBase(std::move(bodies), options.rate, options.latency), options_(options) {
  command_ = std::make_unique<UdpSocket>(
      Endpoint{options.bind_any ? "0.0.0.0" : "127.0.0.1", options.command_port}, true);
  command_port_ = command_->local_endpoint().port;
  if (options.multicast) {
    data_ = std::make_unique<UdpSocket>(Endpoint{"127.0.0.1", 0});
    data_->set_multicast_interface("127.0.0.1");
  }
  thread_ = std::thread([this] { run(); });
}

NatNetTestServer::~NatNetTestServer() { stop(); }

void NatNetTestServer::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  command_.reset();
  data_.reset();
}

std::size_t NatNetTestServer::clients() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return clients_.size();
}

std::vector<Endpoint> NatNetTestServer::client_endpoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return clients_;
}

std::optional<natnet::ClientHello> NatNetTestServer::last_hello() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_hello_;
}

std::vector<std::uint8_t> NatNetTestServer::last_frame_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_frame_;
}

std::uint64_t NatNetTestServer::server_ticks(double seconds) const {
  // Ticks since the server's "Motive start", 1000 s before tau = 0, on a clock running
  // clock_drift fast.
  return static_cast<std::uint64_t>(std::llround(
      (1000.0 + seconds * (1.0 + options_.clock_drift)) *
      static_cast<double>(options_.clock_frequency)));
}

void NatNetTestServer::run() {
  for (std::uint64_t k = 0; !stop_.load(); ++k) {
    // Answer commands until frame k is due (poll() paces the stream; it synchronises nothing).
    while (!stop_.load()) {
      const auto left = due(k) - std::chrono::steady_clock::now();
      if (left <= std::chrono::steady_clock::duration::zero()) break;
      const std::array<int, 1> fds{command_->fd()};
      std::array<bool, 1> readable{};
      wait_readable(fds, std::min(0.005, std::chrono::duration<double>(left).count()), readable);
      if (readable[0]) handle_commands();
    }
    if (stop_.load()) break;
    handle_commands();
    send_frame(k);
  }
}

void NatNetTestServer::handle_commands() {
  std::vector<std::uint8_t> buffer(70000);
  for (int i = 0; i < 100; ++i) {
    Endpoint from;
    bool truncated = false;
    const auto n = command_->receive(buffer, from, truncated);
    if (!n) return;
    natnet::Packet packet;
    if (natnet::split_packet(std::span(buffer.data(), *n), packet) != natnet::ParseError::kNone) continue;
    const auto id = static_cast<natnet::MessageId>(packet.id);
    natnet::ClientHello hello;
    const bool hello_ok =
        natnet::parse_client_hello(packet.payload, hello) == natnet::ParseError::kNone;
    if ((id == natnet::MessageId::kConnect || id == natnet::MessageId::kDiscovery) &&
        options_.require_hello && !hello_ok) {
      continue;  // as a server that checks the payload: a bare CONNECT gets no answer
    }
    if (id == natnet::MessageId::kConnect || id == natnet::MessageId::kKeepAlive) {
      if (id == natnet::MessageId::kKeepAlive) ++keepalives_;
      std::lock_guard<std::mutex> lock(mutex_);
      if (id == natnet::MessageId::kConnect && hello_ok) last_hello_ = hello;
      if (std::find(clients_.begin(), clients_.end(), from) == clients_.end()) clients_.push_back(from);
    }
    if (id == natnet::MessageId::kEchoRequest && options_.answer_echo &&
        packet.payload.size() == natnet::kEchoRequestBytes) {
      ++echoes_;
      std::uint64_t request = 0;
      std::memcpy(&request, packet.payload.data(), 8);
      command_->send_to(natnet::encode_echo_response(
                            request, server_ticks(std::chrono::duration<double>(
                                                      std::chrono::steady_clock::now() - start_steady_)
                                                      .count())),
                        from);
    }
    if (id == natnet::MessageId::kDiscovery) ++discoveries_;
    if (id == natnet::MessageId::kConnect || id == natnet::MessageId::kDiscovery) {
      command_->send_to(natnet::encode_server_info(natnet::make_server_info(
                            "wingswarm NatNet test server", options_.version,
                            options_.clock_frequency, options_.data_port, options_.multicast,
                            options_.multicast ? options_.multicast_group : "239.255.42.99")),
                        from);
    } else if (id == natnet::MessageId::kRequestModelDef) {
      std::vector<natnet::RigidBodyDescription> defs;
      for (const auto& b : bodies_) defs.push_back({b.name, b.id, -1, {}});
      command_->send_to(natnet::encode_model_definitions(defs, options_.version), from);
    }
  }
}

void NatNetTestServer::send_frame(std::uint64_t k) {
  if (!options_.stream) return;
  const double tau = static_cast<double>(k) / rate_;
  const auto tracked = tracked_now();
  natnet::FrameContent c;
  c.frame_number = static_cast<std::int32_t>(k);
  for (const auto& b : bodies_) {
    natnet::RigidBodyPose pose;
    pose.id = b.id;
    const Eigen::Vector3d p = to_motive(b.trajectory.p_W(tau));
    const Eigen::Quaterniond q = motive_attitude(b.trajectory.euler(tau));
    const bool on = tracked.at(b.id);
    // Motive sends zeros for an untracked body, with the params bit cleared.
    pose.position = on ? std::array<float, 3>{static_cast<float>(p.x()), static_cast<float>(p.y()),
                                              static_cast<float>(p.z())}
                       : std::array<float, 3>{};
    pose.quaternion = on ? std::array<float, 4>{static_cast<float>(q.x()), static_cast<float>(q.y()),
                                                static_cast<float>(q.z()), static_cast<float>(q.w())}
                         : std::array<float, 4>{};
    pose.mean_error = 2e-4F;
    pose.params = on ? natnet::kRigidBodyTrackingValid : 0;
    c.rigid_bodies.push_back(pose);
  }
  c.unlabeled_markers = 2;
  c.labeled_markers = 3;
  const auto ticks = [this](double seconds) { return server_ticks(seconds); };
  c.timestamp = 1000.0 + tau * (1.0 + options_.clock_drift);
  c.mid_exposure = ticks(tau);
  c.data_received = ticks(tau + 0.001);
  const auto now = std::chrono::steady_clock::now();
  c.transmit = ticks(std::chrono::duration<double>(now - start_steady_).count());
  const auto bytes = natnet::encode_frame(c, options_.version);
  std::vector<Endpoint> clients;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    clients = clients_;
  }
  // Recorded before it is sent, so that a test never sees a sample of an unrecorded frame.
  record({k, tau, start_system_ + tau, now, tracked});
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_frame_ = bytes;
  }
  if (options_.multicast) {
    data_->send_to(bytes, Endpoint{options_.multicast_group, options_.data_port});
  } else {
    for (const auto& to : clients) command_->send_to(bytes, to);
  }
  const auto sent = std::chrono::steady_clock::now();
  for (const auto& b : bodies_) record_body_sent(b.id, sent);
  if (options_.send_junk && k % 10 == 5) {
    // A truncated frame, a frame whose header lies about its length, a frame with a lying
    // rigid-body count, and noise: the gateway must drop all of them.
    std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2));
    std::vector<std::uint8_t> lying = bytes;
    lying[2] ^= 0x10;
    std::vector<std::uint8_t> count = bytes;
    const std::size_t at = natnet::kHeaderBytes + 4 + (options_.version.has_section_sizes() ? 8 : 4) +
                           (options_.version.has_section_sizes() ? 8 + 24 : 4 + 24);
    count[at + 1] = 0x7F;
    std::vector<std::uint8_t> noise(1000, 0xA5);
    for (const std::vector<std::uint8_t>* junk : {&cut, &lying, &count, &noise}) {
      if (options_.multicast) {
        data_->send_to(*junk, Endpoint{options_.multicast_group, options_.data_port});
      } else {
        for (const auto& to : clients) command_->send_to(*junk, to);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
VrpnTestServer::VrpnTestServer(const VrpnServerOptions& options, std::vector<TestBody> bodies)
    : TestServerBase(std::move(bodies), options.rate, options.latency),
      options_(options),
      listener_(listen_tcp(Endpoint{"127.0.0.1", options.port})),
      port_(bound_port(listener_.get())) {
  thread_ = std::thread([this] { run(); });
}

VrpnTestServer::~VrpnTestServer() { stop(); }

void VrpnTestServer::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  listener_.reset();
}

void VrpnTestServer::run() {
  while (!stop_.load()) {
    pollfd p{listener_.get(), POLLIN, 0};
    if (::poll(&p, 1, 10) != 1) continue;
    FileDescriptor client(::accept4(listener_.get(), nullptr, nullptr, SOCK_CLOEXEC));
    if (!client.valid()) continue;
    ++connections_;
    serve(client.get());
  }
}

namespace {

using Bytes = std::vector<std::uint8_t>;
void append(Bytes& a, const Bytes& b) { a.insert(a.end(), b.begin(), b.end()); }

}  // namespace

bool VrpnTestServer::serve(int fd) {
  // Cookies: read the client's (within 1 s), send ours.
  Bytes cookie(vrpn::kCookieBytes);
  std::size_t got = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (got < cookie.size() && std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 10) != 1) continue;
    const auto n = ::recv(fd, cookie.data() + got, cookie.size() - got, 0);
    if (n <= 0) return false;
    got += static_cast<std::size_t>(n);
  }
  if (got < cookie.size() || !vrpn::cookie_compatible(cookie)) return false;
  const auto ours = vrpn::make_cookie();
  Bytes hello(ours.begin(), ours.end());
  // Server-side ids: sender i+10 for body i, Pos_Quat type 4, a velocity type 7.
  append(hello, vrpn::encode_description(vrpn::kTypeDescription, 7, "vrpn_Tracker Velocity"));
  append(hello, vrpn::encode_description(vrpn::kTypeDescription, 4, vrpn::kPosQuatTypeName));
  for (std::size_t i = 0; i < bodies_.size(); ++i) {
    append(hello, vrpn::encode_description(vrpn::kSenderDescription, static_cast<std::int32_t>(10 + i),
                                           bodies_[i].name));
  }
  if (!write_all(fd, hello, 1.0)) return false;

  // Frames continue from where the stream is now (frame numbers follow time).
  auto k = static_cast<std::uint64_t>(std::max(
      0.0, std::ceil(std::chrono::duration<double>(std::chrono::steady_clock::now() - start_steady_).count() * rate_)));
  std::uint32_t sequence = 0;
  for (; !stop_.load(); ++k) {
    while (!stop_.load() && std::chrono::steady_clock::now() < due(k)) {
      // Pacing; also notices the client closing.
      pollfd p{fd, POLLIN, 0};
      const auto left = std::chrono::duration<double>(due(k) - std::chrono::steady_clock::now()).count();
      if (::poll(&p, 1, std::max(0, static_cast<int>(left * 1000.0))) == 1) {
        std::uint8_t scratch[256];
        if (::recv(fd, scratch, sizeof(scratch), MSG_DONTWAIT) == 0) return false;
      }
    }
    if (stop_.load()) break;
    const double tau = static_cast<double>(k) / rate_;
    const double frame_time = start_system_ + tau;
    const auto sec = static_cast<std::uint32_t>(std::floor(frame_time));
    const auto usec = static_cast<std::uint32_t>(std::llround((frame_time - std::floor(frame_time)) * 1e6)) % 1000000U;
    const auto tracked = tracked_now();
    std::vector<Bytes> messages;
    std::vector<std::pair<std::size_t, std::int32_t>> report_ends;  // byte offset, body id
    std::size_t offset = 0;
    for (std::size_t i = 0; i < bodies_.size(); ++i) {
      const auto& b = bodies_[i];
      if (!tracked.at(b.id)) continue;  // VRPN sends nothing for a lost body
      const Eigen::Vector3d p = to_motive(b.trajectory.p_W(tau));
      const Eigen::Quaterniond q = motive_attitude(b.trajectory.euler(tau));
      const auto payload = vrpn::encode_pos_quat(0, {p.x(), p.y(), p.z()}, {q.x(), q.y(), q.z(), q.w()});
      messages.push_back(vrpn::encode_message(static_cast<std::int32_t>(10 + i), 4, sec, usec, sequence++, payload));
      offset += messages.back().size();
      report_ends.emplace_back(offset, b.id);
      if (k % 4 == 1 && i == 0) {
        // Between reports: a velocity report (another type) and a repeated sender description.
        messages.push_back(vrpn::encode_message(static_cast<std::int32_t>(10 + i), 7, sec, usec, sequence++, Bytes(72, 0)));
        messages.push_back(vrpn::encode_description(vrpn::kSenderDescription, static_cast<std::int32_t>(10 + i), b.name));
        offset += messages[messages.size() - 2].size() + messages.back().size();
      }
    }
    std::size_t written = 0;
    std::size_t reported = 0;
    const auto wrote = [&](std::size_t n) {
      written += n;
      const auto at = std::chrono::steady_clock::now();
      for (; reported < report_ends.size() && report_ends[reported].first <= written; ++reported) {
        record_body_sent(report_ends[reported].second, at);
      }
    };
    Bytes all;
    for (const auto& m : messages) append(all, m);
    record({sequence, tau, frame_time, std::chrono::steady_clock::now(), tracked});
    bool ok = true;
    switch (k % 4) {
      case 0:  // each message in its own write
        for (const auto& m : messages) {
          ok = ok && write_all(fd, m, 1.0);
          if (ok) wrote(m.size());
        }
        break;
      case 3: {  // the frame split mid-message across two writes
        const std::size_t half = std::min(all.size() / 2 + 3, all.size());
        ok = write_all(fd, std::span(all).first(half), 1.0);
        if (ok) wrote(half);
        if (ok && half < all.size()) {
          ok = write_all(fd, std::span(all).subspan(half), 1.0);
          if (ok) wrote(all.size() - half);
        }
        break;
      }
      default:  // several messages in one write
        ok = write_all(fd, all, 1.0);
        if (ok) wrote(all.size());
        break;
    }
    if (!ok) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
GatewayProcess::GatewayProcess(const std::string& config_yaml, const std::string& log_file,
                               double stats_interval) {
  char path[] = "/tmp/wingswarm_mocap_test_XXXXXX.yaml";
  const int fd = mkstemps(path, 5);
  if (fd < 0) throw std::runtime_error("cannot create a temporary config file");
  ::close(fd);
  config_path_ = path;
  std::ofstream(config_path_) << config_yaml;
  std::string exe = WINGSWARM_MOCAP_EXECUTABLE;
  std::string config_flag = "--config";
  std::string stats_flag = "--stats-interval";
  std::string stats = std::to_string(stats_interval);
  char* argv[] = {exe.data(), config_flag.data(), config_path_.data(), stats_flag.data(), stats.data(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!log_file.empty()) {
    posix_spawn_file_actions_addopen(&actions, 1, log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
  }
  const int rc = posix_spawn(&pid_, exe.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + exe);
}

GatewayProcess::~GatewayProcess() {
  stop();
  std::remove(config_path_.c_str());
}

int GatewayProcess::wait_exit(double timeout) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  int status = 0;
  while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polling a child's exit
  }
  return -2;
}

int GatewayProcess::stop(double timeout) {
  if (pid_ <= 0) return 0;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polling a child's exit
  }
  kill(pid_, SIGKILL);
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return -1;
}

// ---------------------------------------------------------------------------------------------
StateRecorder::StateRecorder(int domain)
    : participant_({domain, "mocap_test_reader", "", dds::Transport::kDefault, "", {}, {}, {}}),
      reader_(participant_, dds::topics::kState, dds::profiles::kState,
              [this](const msg::State& m, const eprosima::fastdds::dds::SampleInfo&) {
                const auto s = dds::from_msg(m);
                if (!s) return;
                std::lock_guard<std::mutex> lock(mutex_);
                samples_.push_back({*s, std::chrono::steady_clock::now()});
                cv_.notify_all();
              }) {}

bool StateRecorder::wait_for(const std::function<bool(const std::vector<Received>&)>& done,
                             double timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return done(samples_); });
}

std::vector<Received> StateRecorder::samples() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return samples_;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream o;
  o << f.rdbuf();
  return o.str();
}

std::size_t count_lines(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    const std::size_t end = std::min(text.find('\n', begin), text.size());
    if (text.substr(begin, end - begin).find(needle) != std::string::npos) ++n;
    begin = end + 1;
  }
  return n;
}

std::size_t count(const std::vector<Received>& s, core::AgentId agent,
                  std::optional<core::StateQuality> quality) {
  std::size_t n = 0;
  for (const auto& r : s) {
    if (r.state.agent_id == agent && (!quality || r.state.quality == *quality)) ++n;
  }
  return n;
}

}  // namespace wingswarm::mocap::testing

namespace wingswarm::mocap::testing {
void expect_invalid_only_after_server_pauses(const std::vector<Received>& samples,
                                             const TestServerBase& server,
                                             const std::map<core::AgentId, std::int32_t>& bodies) {
  constexpr double kPeriod = 0.0105;  // one frame period and a little [s]
  for (const auto& r : samples) {
    if (r.state.valid() || r.state.quality == core::StateQuality::kFirstFrame) continue;
    const auto body = bodies.find(r.state.agent_id);
    if (body == bodies.end()) continue;  // another test's agent on a shared domain
    const auto sends = server.body_sends(body->second);
    bool paused = sends.empty() ||
                  std::chrono::duration<double>(r.at - sends.back()).count() > kPeriod;
    for (std::size_t i = 1; i < sends.size() && !paused; ++i) {
      const double gap = std::chrono::duration<double>(sends[i] - sends[i - 1]).count();
      const double since = std::chrono::duration<double>(r.at - sends[i - 1]).count();
      paused = gap > kPeriod && since > 0.0 && since < 0.1;
    }
    EXPECT_TRUE(paused) << "agent " << r.state.agent_id << " frame " << r.state.frame_number
                        << " quality " << static_cast<int>(r.state.quality)
                        << " with no pause of the server to explain it";
  }
}
}  // namespace wingswarm::mocap::testing
