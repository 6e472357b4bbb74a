#pragma once
// Maps a motion-capture server's clock onto the swarm clock without a clock-sync protocol.
// Each packet gives one bound: offset <= receipt time - server transmit time (the network delay is
// never negative). The estimate is the smallest bound seen, allowed to creep up at max_drift so
// that clock drift and a rare fast packet do not pin it for ever; two packets in a row more than
// reset_threshold above it (a restarted server) start again. The bound used is the second
// smallest of the last kWindow packets': a single packet with a corrupted transmit time cannot
// pin every later stamp, while a stream whose every other packet is late still gives the on-time
// ones. Where the two clocks' drift is known (NatNet's echo measures it) the estimate moves with
// it as well, so a server clock that runs slow by more than max_drift is followed too.

#include <array>
#include <cstddef>

namespace wingswarm::mocap {

/// Settings of a ServerClockMapping.
struct ClockMappingSettings {
  double max_drift = 1e-4;        ///< largest relative drift of the two clocks [s/s]
  double reset_threshold = 0.25;  ///< a bound this far above the estimate restarts it [s]
};

/// Running estimate of swarm time minus server time.
class ServerClockMapping {
 public:
  explicit ServerClockMapping(ClockMappingSettings settings = {}) : settings_(settings) {}

  /// Adds one packet: transmitted at server time `server_transmit` [s], received at swarm time
  /// `receipt` [s]; `drift` is the offset's known rate of change [s/s] (0: unknown). Returns the
  /// updated offset (swarm - server) [s].
  double update(double server_transmit, double receipt, double drift = 0.0) noexcept;

  /// Swarm time of a server time [s]; only meaningful once initialised().
  double to_swarm(double server_time) const noexcept { return server_time + offset_; }
  bool initialised() const noexcept { return initialised_; }
  double offset() const noexcept { return offset_; }
  void reset() noexcept {
    initialised_ = false;
    count_ = 0;
    above_ = 0;
  }
  /// Packets whose bounds are weighed together.
  static constexpr std::size_t kWindow = 8;

 private:
  ClockMappingSettings settings_;
  bool initialised_ = false;
  double offset_ = 0.0;
  double last_receipt_ = 0.0;
  std::array<double, kWindow> bounds_{};  // of the last packets, a ring
  std::size_t count_ = 0;                  // packets since the reset
  double previous_bound_ = 0.0;
  int above_ = 0;                          // packets in a row far above the estimate
};

}  // namespace wingswarm::mocap
