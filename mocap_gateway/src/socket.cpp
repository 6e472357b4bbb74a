#include "socket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <system_error>
#include <vector>

namespace wingswarm::mocap {

namespace {

[[noreturn]] void throw_errno(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

void set_nonblocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) throw_errno("fcntl(O_NONBLOCK)");
}

int to_poll_ms(double seconds) {
  if (!(seconds > 0.0)) return 0;
  return static_cast<int>(std::min(std::ceil(seconds * 1000.0), 60000.0));
}

const sockaddr* as_sockaddr(const sockaddr_in* a) {
  return reinterpret_cast<const sockaddr*>(a);  // NOLINT: the POSIX socket API
}
sockaddr* as_sockaddr(sockaddr_in* a) {
  return reinterpret_cast<sockaddr*>(a);  // NOLINT: the POSIX socket API
}

}  // namespace

sockaddr_in Endpoint::to_sockaddr() const {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1) {
    throw std::invalid_argument("not an IPv4 address: '" + address + "'");
  }
  return a;
}

Endpoint Endpoint::from_sockaddr(const sockaddr_in& a) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.sin_addr, text, sizeof(text));
  return {text, ntohs(a.sin_port)};
}

void FileDescriptor::reset() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

UdpSocket::UdpSocket(const Endpoint& local, bool reuse_address)
    : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
  if (!fd_.valid()) throw_errno("socket(UDP)");
  set_nonblocking(fd_.get());
  if (reuse_address) {
    const int one = 1;
    setsockopt(fd_.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  }
  // Room for a burst of frames while the gateway is descheduled.
  const int buffer = 1 << 20;
  setsockopt(fd_.get(), SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
  const sockaddr_in a = local.to_sockaddr();
  if (::bind(fd_.get(), as_sockaddr(&a), sizeof(a)) != 0) throw_errno("bind(" + local.to_string() + ")");
}

void UdpSocket::join_multicast(const std::string& group, const std::string& interface_address) {
  ip_mreq m{};
  if (inet_pton(AF_INET, group.c_str(), &m.imr_multiaddr) != 1 ||
      inet_pton(AF_INET, interface_address.c_str(), &m.imr_interface) != 1) {
    throw std::invalid_argument("bad multicast group '" + group + "' or interface '" +
                                interface_address + "'");
  }
  if (setsockopt(fd_.get(), IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof(m)) != 0) {
    throw_errno("IP_ADD_MEMBERSHIP " + group + " on " + interface_address);
  }
  const unsigned char loop = 1;
  setsockopt(fd_.get(), IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop));
}

void UdpSocket::enable_broadcast() {
  const int one = 1;
  if (setsockopt(fd_.get(), SOL_SOCKET, SO_BROADCAST, &one, sizeof(one)) != 0) {
    throw_errno("SO_BROADCAST");
  }
}

void UdpSocket::set_multicast_interface(const std::string& interface_address) {
  in_addr a{};
  if (inet_pton(AF_INET, interface_address.c_str(), &a) != 1) {
    throw std::invalid_argument("bad interface '" + interface_address + "'");
  }
  if (setsockopt(fd_.get(), IPPROTO_IP, IP_MULTICAST_IF, &a, sizeof(a)) != 0) {
    throw_errno("IP_MULTICAST_IF " + interface_address);
  }
  const unsigned char loop = 1;
  setsockopt(fd_.get(), IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop));
}

bool UdpSocket::send_to(std::span<const std::uint8_t> bytes, const Endpoint& to) noexcept {
  sockaddr_in a{};
  try {
    a = to.to_sockaddr();
  } catch (...) {
    return false;
  }
  const auto n = ::sendto(fd_.get(), bytes.data(), bytes.size(), MSG_NOSIGNAL, as_sockaddr(&a),
                          sizeof(a));
  return n == static_cast<ssize_t>(bytes.size());
}

std::optional<std::size_t> UdpSocket::receive(std::span<std::uint8_t> buffer, Endpoint& from,
                                              bool& truncated) noexcept {
  sockaddr_in a{};
  socklen_t length = sizeof(a);
  // MSG_TRUNC makes recvfrom return the datagram's real length, so oversize is detectable.
  const auto n = ::recvfrom(fd_.get(), buffer.data(), buffer.size(), MSG_TRUNC, as_sockaddr(&a),
                            &length);
  if (n < 0) return std::nullopt;
  from = Endpoint::from_sockaddr(a);
  truncated = static_cast<std::size_t>(n) > buffer.size();
  return std::min(static_cast<std::size_t>(n), buffer.size());
}

Endpoint UdpSocket::local_endpoint() const {
  sockaddr_in a{};
  socklen_t length = sizeof(a);
  if (getsockname(fd_.get(), as_sockaddr(&a), &length) != 0) throw_errno("getsockname");
  return Endpoint::from_sockaddr(a);
}

void wait_readable(std::span<const int> fds, double timeout, std::span<bool> readable) noexcept {
  std::vector<pollfd> p;
  for (int fd : fds) p.push_back(pollfd{fd, POLLIN, 0});
  const int n = ::poll(p.data(), p.size(), to_poll_ms(timeout));
  for (std::size_t i = 0; i < fds.size() && i < readable.size(); ++i) {
    readable[i] = n > 0 && fds[i] >= 0 && (p[i].revents & (POLLIN | POLLERR | POLLHUP)) != 0;
  }
}

FileDescriptor connect_tcp(const Endpoint& to, double timeout) noexcept {
  sockaddr_in a{};
  try {
    a = to.to_sockaddr();
  } catch (...) {
    return {};
  }
  FileDescriptor fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!fd.valid()) return {};
  const int flags = fcntl(fd.get(), F_GETFL, 0);
  if (flags < 0 || fcntl(fd.get(), F_SETFL, flags | O_NONBLOCK) < 0) return {};
  const int one = 1;
  setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  if (::connect(fd.get(), as_sockaddr(&a), sizeof(a)) != 0) {
    if (errno != EINPROGRESS) return {};
    pollfd p{fd.get(), POLLOUT, 0};
    if (::poll(&p, 1, to_poll_ms(timeout)) != 1) return {};
    int error = 0;
    socklen_t length = sizeof(error);
    if (getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &error, &length) != 0 || error != 0) return {};
  }
  return fd;
}

FileDescriptor listen_tcp(const Endpoint& local) {
  FileDescriptor fd(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!fd.valid()) throw_errno("socket(TCP)");
  const int one = 1;
  setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  const sockaddr_in a = local.to_sockaddr();
  if (::bind(fd.get(), as_sockaddr(&a), sizeof(a)) != 0) throw_errno("bind(" + local.to_string() + ")");
  if (::listen(fd.get(), 4) != 0) throw_errno("listen");
  return fd;
}

std::uint16_t bound_port(int fd) {
  sockaddr_in a{};
  socklen_t length = sizeof(a);
  if (getsockname(fd, as_sockaddr(&a), &length) != 0) throw_errno("getsockname");
  return ntohs(a.sin_port);
}

bool write_all(int fd, std::span<const std::uint8_t> bytes, double timeout) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const auto n = ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return false;
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0.0) return false;
    pollfd p{fd, POLLOUT, 0};
    if (::poll(&p, 1, to_poll_ms(left)) < 0 && errno != EINTR) return false;
  }
  return true;
}

}  // namespace wingswarm::mocap
