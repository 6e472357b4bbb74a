#pragma once
// A serial port in raw mode (termios): 8N1, no flow control, no line discipline, any baud rate
// Linux accepts (termios2 / BOTHER, so 250000 works). Non-blocking; RAII closes the port.

#include <cstddef>
#include <cstdint>
#include <string>

namespace wingswarm::rc {

class SerialPort {
 public:
  /// Opens and configures `path` for exclusive use.
  /// @throws std::runtime_error naming the port and the system error.
  SerialPort(const std::string& path, std::uint32_t baud);
  /// Adopts an open descriptor (e.g. one end of a pseudo-terminal) and configures it.
  SerialPort(int fd, std::uint32_t baud, std::string name);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Writes what the kernel takes without blocking; returns bytes written (0 when full).
  /// @throws std::runtime_error on a device error (e.g. the adapter was unplugged).
  std::size_t write(const std::uint8_t* data, std::size_t size);
  /// Reads what is available without blocking; returns bytes read (0 when none).
  /// @throws std::runtime_error on a device error.
  std::size_t read(std::uint8_t* data, std::size_t capacity);
  /// Waits up to timeout_ms for input; true if some is available.
  bool wait_readable(int timeout_ms);

  int fd() const { return fd_; }
  const std::string& name() const { return name_; }

 private:
  void configure(std::uint32_t baud);
  int fd_ = -1;
  std::string name_;
};

}  // namespace wingswarm::rc
