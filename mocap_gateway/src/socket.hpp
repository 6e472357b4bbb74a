#pragma once
// Thin RAII wrappers over POSIX IPv4 sockets for the gateway's clients and the test servers.
// Errors while setting up throw std::system_error naming the call and the address; errors while
// running are return values (the caller counts them and reconnects).

#include <netinet/in.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace wingswarm::mocap {

/// An IPv4 address and port.
struct Endpoint {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;
  sockaddr_in to_sockaddr() const;  ///< @throws std::invalid_argument for a bad address
  static Endpoint from_sockaddr(const sockaddr_in& a);
  std::string to_string() const { return address + ":" + std::to_string(port); }
  friend bool operator==(const Endpoint&, const Endpoint&) = default;
};

/// An owned file descriptor, closed on destruction.
class FileDescriptor {
 public:
  FileDescriptor() = default;
  explicit FileDescriptor(int fd) noexcept : fd_(fd) {}
  ~FileDescriptor() { reset(); }
  FileDescriptor(FileDescriptor&& o) noexcept : fd_(o.release()) {}
  FileDescriptor& operator=(FileDescriptor&& o) noexcept {
    if (this != &o) {
      reset();
      fd_ = o.release();
    }
    return *this;
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  int get() const noexcept { return fd_; }
  bool valid() const noexcept { return fd_ >= 0; }
  int release() noexcept {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void reset() noexcept;

 private:
  int fd_ = -1;
};

/// A non-blocking UDP socket.
class UdpSocket {
 public:
  /// Binds to `local` (port 0: any free port). @throws std::system_error.
  explicit UdpSocket(const Endpoint& local, bool reuse_address = false);
  /// Joins `group` on the interface `interface_address`, with loopback of own sends enabled.
  void join_multicast(const std::string& group, const std::string& interface_address);
  /// Allows sending to broadcast addresses (SO_BROADCAST).
  void enable_broadcast();
  /// Sends multicast through the interface `interface_address`.
  void set_multicast_interface(const std::string& interface_address);
  /// Sends one datagram; false on error (e.g. nobody listening).
  bool send_to(std::span<const std::uint8_t> bytes, const Endpoint& to) noexcept;
  /// Receives one datagram if one is queued: its size (may be 0), or nullopt if none.
  /// A datagram longer than `buffer` is reported with truncated = true.
  std::optional<std::size_t> receive(std::span<std::uint8_t> buffer, Endpoint& from,
                                     bool& truncated) noexcept;
  Endpoint local_endpoint() const;
  int fd() const noexcept { return fd_.get(); }

 private:
  FileDescriptor fd_;
};

/// Waits until one of the descriptors is readable or `timeout` [s] passes. Returns, for each
/// descriptor (-1 entries are ignored), whether it is readable.
void wait_readable(std::span<const int> fds, double timeout, std::span<bool> readable) noexcept;

/// Opens a non-blocking TCP connection to `to`, waiting at most `timeout` [s]. Invalid on failure.
FileDescriptor connect_tcp(const Endpoint& to, double timeout) noexcept;

/// A TCP listening socket (for test servers). @throws std::system_error.
FileDescriptor listen_tcp(const Endpoint& local);
/// Port a socket is bound to.
std::uint16_t bound_port(int fd);

/// Writes all bytes to a blocking or non-blocking socket within `timeout` [s]; false on error.
bool write_all(int fd, std::span<const std::uint8_t> bytes, double timeout) noexcept;

}  // namespace wingswarm::mocap
