#include "vrpn_client.hpp"

#include <fcntl.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

namespace wingswarm::mocap {

namespace {

void add(vrpn::StreamCounters& a, const vrpn::StreamCounters& b) {
  a.messages += b.messages;
  a.poses += b.poses;
  a.descriptions += b.descriptions;
  a.bad_descriptions += b.bad_descriptions;
  a.bad_pose_lengths += b.bad_pose_lengths;
  a.unknown_senders += b.unknown_senders;
  a.other_messages += b.other_messages;
}

int poll_ms(double seconds) {
  return seconds > 0.0 ? static_cast<int>(std::min(std::ceil(seconds * 1000.0), 60000.0)) : 0;
}

}  // namespace

VrpnClient::VrpnClient(const VrpnSettings& settings, std::function<double()> clock)
    : settings_(settings),
      clock_(std::move(clock)),
      server_{settings.server_address, settings.port},
      buffer_(1 << 16) {
  server_.to_sockaddr();  // validates the address now (throws std::invalid_argument)
}

VrpnCounters VrpnClient::counters() const {
  VrpnCounters c = counters_;
  add(c.stream, parser_.counters());
  return c;
}

void VrpnClient::poll(double timeout, MocapSink& sink) {
  double now = clock_();
  if (state_ == State::kIdle) {
    if (now - state_since_ >= settings_.reconnect_interval) {
      start_connect(now);
    } else {
      timeout = std::min(timeout, settings_.reconnect_interval - (now - state_since_));
    }
  }
  if (state_ == State::kIdle) {
    ::poll(nullptr, 0, poll_ms(timeout));
    return;
  }
  pollfd p{fd_.get(), static_cast<short>(state_ == State::kConnecting ? POLLOUT : POLLIN), 0};
  const int n = ::poll(&p, 1, poll_ms(timeout));
  now = clock_();
  if (state_ == State::kConnecting) {
    if (n == 1) {
      finish_connect(now, sink);
    } else if (now - state_since_ > settings_.connect_timeout) {
      connect_failed(now, ETIMEDOUT);
    }
    return;
  }
  if (n == 1) read(now, sink);
  if (state_ == State::kConnected && now - last_bytes_ > settings_.idle_timeout) {
    spdlog::warn("vrpn: {} silent for {:.1f} s: reconnecting", server_.to_string(),
                 settings_.idle_timeout);
    ++counters_.idle_timeouts;
    close(now);
  }
}

void VrpnClient::start_connect(double now) {
  const sockaddr_in a = server_.to_sockaddr();
  FileDescriptor fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  state_since_ = now;
  if (!fd.valid() || fcntl(fd.get(), F_SETFL, fcntl(fd.get(), F_GETFL, 0) | O_NONBLOCK) != 0) {
    connect_failed(now, errno);
    return;
  }
  const int one = 1;
  setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  const int rc = ::connect(fd.get(), reinterpret_cast<const sockaddr*>(&a),  // NOLINT: POSIX
                           sizeof(a));
  if (rc != 0 && errno != EINPROGRESS) {
    connect_failed(now, errno);
    return;
  }
  fd_ = std::move(fd);
  state_ = State::kConnecting;
}

void VrpnClient::finish_connect(double now, MocapSink& sink) {
  int error = 0;
  socklen_t length = sizeof(error);
  if (getsockopt(fd_.get(), SOL_SOCKET, SO_ERROR, &error, &length) != 0 || error != 0) {
    connect_failed(now, error != 0 ? error : errno);
    return;
  }
  const auto cookie = vrpn::make_cookie();
  if (!write_all(fd_.get(), cookie, settings_.connect_timeout)) {
    connect_failed(now, errno != 0 ? errno : EPIPE);
    return;
  }
  add(counters_.stream, parser_.counters());
  parser_ = vrpn::StreamParser();
  clock_mapping_.reset();
  state_ = State::kConnected;
  state_since_ = now;
  last_bytes_ = now;
  ++counters_.connections;
  spdlog::info("vrpn: connected to {}", server_.to_string());
  // Sender and type ids are per connection, and the server's time base may have changed.
  sink.on_source_restart();
}

void VrpnClient::read(double now, MocapSink& sink) {
  // Bounded: at most this many reads per poll, so the watchdog always gets its turn.
  for (int i = 0; i < 64 && state_ == State::kConnected; ++i) {
    const auto n = ::recv(fd_.get(), buffer_.data(), buffer_.size(), MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      spdlog::warn("vrpn: {} closed the connection", server_.to_string());
      ++counters_.remote_closes;
      close(now);
      return;
    }
    if (n < 0) return;
    counters_.bytes += static_cast<std::uint64_t>(n);
    last_bytes_ = now;
    poses_.clear();
    const auto status =
        parser_.feed(std::span<const std::uint8_t>(buffer_.data(), static_cast<std::size_t>(n)), poses_);
    for (const auto& pose : poses_) {
      RigidBodyObservation body;
      body.name = pose.sender;
      body.sensor = pose.sensor;
      body.tracked = true;  // VRPN sends nothing for a lost body: silence is tracking loss
      body.p_M = {pose.position[0], pose.position[1], pose.position[2]};
      body.q_MR = Eigen::Quaterniond(pose.quaternion[3], pose.quaternion[0], pose.quaternion[1],
                                     pose.quaternion[2]);
      body.frame_number = pose.sequence;
      body.source_time = pose.time;
      if (settings_.stamp == VrpnStamp::kServerClock) {
        body.stamp = pose.time + settings_.clock_offset;
      } else {
        clock_mapping_.update(pose.time, now);
        body.stamp = clock_mapping_.to_swarm(pose.time);
      }
      body.receipt = now;
      last_pose_receipt_ = now;
      last_failure_ = 0;
      sink.on_rigid_body(body);
    }
    if (status != vrpn::StreamStatus::kOk) {
      if (status == vrpn::StreamStatus::kBadCookie) ++counters_.bad_cookies;
      if (status == vrpn::StreamStatus::kBadLength) ++counters_.bad_lengths;
      if (status == vrpn::StreamStatus::kDisconnected) ++counters_.remote_closes;
      // Once per reason, as connect failures: a wrong server keeps answering the same way.
      if (-static_cast<int>(status) != last_failure_) {
        spdlog::warn("vrpn: closing the connection to {}: {}", server_.to_string(),
                     vrpn::to_string(status));
        last_failure_ = -static_cast<int>(status);
      }
      close(now);
      return;
    }
  }
}

void VrpnClient::connect_failed(double now, int error) {
  ++counters_.connect_failures;
  if (error != last_failure_) {
    // Once per reason, not every reconnect_interval: a server that is down stays down a while.
    spdlog::warn("vrpn: cannot connect to {}: {}{}", server_.to_string(), std::strerror(error),
                 error == ECONNREFUSED ? " (nothing listens there: is Motive's VRPN streaming on, "
                                         "and the port vrpn.port?)"
                                       : "");
    last_failure_ = error;
  }
  close(now);
}

void VrpnClient::close(double now) {
  fd_.reset();
  state_ = State::kIdle;
  state_since_ = now;
}

}  // namespace wingswarm::mocap
