#include "wingswarm/rc/serial_port.hpp"

// termios2 (for any baud rate, via BOTHER) lives in the kernel's header, which clashes with
// glibc's <termios.h>: this file uses only the kernel's definitions.
#include <asm/termbits.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace wingswarm::rc {

namespace {
[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw std::runtime_error("serial port " + name + ": " + what + ": " + std::strerror(errno));
}
}  // namespace

SerialPort::SerialPort(const std::string& path, std::uint32_t baud) : name_(path) {
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) fail(name_, "cannot open");
  try {
    // A second gateway on the same relay would interleave frames: refuse it.
    if (::ioctl(fd_, TIOCEXCL) != 0) fail(name_, "cannot get exclusive access");
    configure(baud);
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

SerialPort::SerialPort(int fd, std::uint32_t baud, std::string name)
    : fd_(fd), name_(std::move(name)) {
  if (fd_ < 0) throw std::runtime_error("serial port " + name_ + ": invalid descriptor");
  const int flags = ::fcntl(fd_, F_GETFL);
  if (flags < 0 || ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK) != 0)
    fail(name_, "cannot make non-blocking");
  configure(baud);
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

void SerialPort::configure(std::uint32_t baud) {
  struct termios2 tio {};
  if (::ioctl(fd_, TCGETS2, &tio) != 0) fail(name_, "not a terminal (TCGETS2)");
  // Raw 8N1: no echo, no line editing, no signals, no CR/LF translation, no flow control.
  tio.c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL |
                                        IXON | IXOFF | IXANY | INPCK);
  tio.c_oflag &= ~static_cast<tcflag_t>(OPOST);
  tio.c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS | CBAUD);
  tio.c_cflag |= static_cast<tcflag_t>(CS8 | CLOCAL | CREAD | BOTHER);
  tio.c_ispeed = baud;
  tio.c_ospeed = baud;
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::ioctl(fd_, TCSETS2, &tio) != 0)
    fail(name_, "cannot set raw mode at " + std::to_string(baud) + " baud");
  struct termios2 check {};
  if (::ioctl(fd_, TCGETS2, &check) != 0) fail(name_, "cannot read back the settings");
  if ((check.c_cflag & CBAUD) == BOTHER && check.c_ospeed != baud) {
    errno = EINVAL;
    fail(name_, "the driver gave " + std::to_string(check.c_ospeed) + " baud instead of " +
                    std::to_string(baud));
  }
  ::ioctl(fd_, TCFLSH, TCIOFLUSH);  // drop bytes queued before we owned the port
}

std::size_t SerialPort::write(const std::uint8_t* data, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      break;
    } else {
      fail(name_, "write failed");
    }
  }
  return done;
}

std::size_t SerialPort::read(std::uint8_t* data, std::size_t capacity) {
  for (;;) {
    const ssize_t n = ::read(fd_, data, capacity);
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
    fail(name_, "read failed");
  }
}

bool SerialPort::wait_readable(int timeout_ms) {
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, timeout_ms);
  if (r < 0 && errno != EINTR) fail(name_, "poll failed");
  if (r > 0 && (p.revents & (POLLERR | POLLNVAL)) != 0) {
    errno = EIO;
    fail(name_, "device error");
  }
  return r > 0 && (p.revents & (POLLIN | POLLHUP)) != 0;
}

}  // namespace wingswarm::rc
