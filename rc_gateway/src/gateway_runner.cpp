#include "wingswarm/rc/gateway_runner.hpp"

#include <algorithm>
#include <array>

namespace wingswarm::rc {

GatewayRunner::GatewayRunner(RcGateway& gateway, SerialPort& port, HealthCallback on_health,
                             FrameCallback on_frame)
    : gateway_(gateway),
      port_(port),
      on_health_(std::move(on_health)),
      on_frame_(std::move(on_frame)) {}

std::uint64_t GatewayRunner::now_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

CommandResult GatewayRunner::submit(const core::ActuatorCommand& command) {
  const double wall =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::lock_guard<std::mutex> lock(mutex_);
  return gateway_.on_command(command, now_us(), wall);
}

LinkHealth GatewayRunner::health() {
  std::lock_guard<std::mutex> lock(mutex_);
  return gateway_.health(now_us());
}

GatewayCounters GatewayRunner::counters() {
  std::lock_guard<std::mutex> lock(mutex_);
  return gateway_.counters();
}

MspDecoderStats GatewayRunner::decoder_stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  return gateway_.decoder_stats();
}

void GatewayRunner::run(std::stop_token stop) {
  const auto& s = gateway_.settings();
  const auto period_us = static_cast<std::uint64_t>(1e6 / s.rate_hz + 0.5);
  const auto health_period_us = static_cast<std::uint64_t>(1e6 / s.health_rate_hz + 0.5);
  std::uint64_t next_frame = now_us();
  std::uint64_t next_health = next_frame;
  std::array<std::uint8_t, 256> rx{};
  while (!stop.stop_requested()) {
    std::uint64_t now = now_us();
    if (now >= next_frame) {
      OutgoingFrame frame;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        frame = gateway_.tick(now);
      }
      if (port_.write(frame.bytes.data(), frame.size) != frame.size) ++short_writes_;
      if (on_frame_) on_frame_(frame, now);
      // Absolute deadlines keep the mean rate exact; after a long stall skip, don't burst.
      next_frame += period_us;
      if (now >= next_frame + period_us) {
        ++overruns_;
        next_frame = now + period_us;
      }
    }
    if (now >= next_health) {
      const auto h = health();
      if (on_health_) on_health_(h);
      next_health = std::max(next_health + health_period_us, now);
    }
    now = now_us();
    const std::uint64_t wake = std::min(next_frame, next_health);
    // poll's timeout is in whole milliseconds: round up so the loop never spins.
    const int timeout_ms = wake > now ? static_cast<int>((wake - now + 999) / 1000) : 0;
    if (port_.wait_readable(std::min(timeout_ms, 50))) {
      for (;;) {
        const std::size_t n = port_.read(rx.data(), rx.size());
        if (n == 0) break;
        std::lock_guard<std::mutex> lock(mutex_);
        gateway_.on_serial_bytes(rx.data(), n, now_us());
      }
    }
  }
}

}  // namespace wingswarm::rc
