#pragma once
// Runs an RcGateway in real time: one frame every 1/rate s on absolute deadlines, acknowledgements
// read as they arrive (poll), health handed to a callback at its own rate. Commands may be
// submitted from any thread (e.g. the DDS listener).

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <stop_token>

#include "wingswarm/rc/rc_gateway.hpp"
#include "wingswarm/rc/serial_port.hpp"

namespace wingswarm::rc {

class GatewayRunner {
 public:
  using HealthCallback = std::function<void(const LinkHealth&)>;
  using FrameCallback = std::function<void(const OutgoingFrame&, std::uint64_t now_us)>;

  GatewayRunner(RcGateway& gateway, SerialPort& port, HealthCallback on_health = {},
                FrameCallback on_frame = {});

  /// Hands a command to the gateway (thread-safe); returns what the gateway did with it.
  CommandResult submit(const core::ActuatorCommand& command);
  /// Runs until `stop` is requested. @throws std::runtime_error on a serial device error.
  void run(std::stop_token stop);

  /// Microseconds on the monotonic clock the runner uses.
  static std::uint64_t now_us();
  /// A consistent copy of the health (thread-safe).
  LinkHealth health();
  /// Copies of the gateway's counters (thread-safe).
  GatewayCounters counters();
  MspDecoderStats decoder_stats();
  /// Frames whose deadline was missed by more than one period (the loop was starved).
  std::uint64_t overruns() const { return overruns_.load(); }
  /// Frames the serial port did not take completely (the relay resynchronises).
  std::uint64_t short_writes() const { return short_writes_.load(); }

 private:
  RcGateway& gateway_;
  SerialPort& port_;
  HealthCallback on_health_;
  FrameCallback on_frame_;
  std::mutex mutex_;
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> short_writes_{0};
};

}  // namespace wingswarm::rc
