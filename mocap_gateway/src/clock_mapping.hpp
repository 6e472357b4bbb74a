#pragma once
// Maps a motion-capture server's clock onto the swarm clock without a clock-sync protocol.
// Each packet gives one bound: offset <= receipt time - server transmit time (the network delay is
// never negative). The estimate is the smallest bound seen, allowed to creep up at max_drift so
// that clock drift and a rare fast packet do not pin it for ever; a jump of more than
// reset_threshold (a restarted server) starts again.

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
  /// `receipt` [s]. Returns the updated offset (swarm - server) [s].
  double update(double server_transmit, double receipt) noexcept;

  /// Swarm time of a server time [s]; only meaningful once initialised().
  double to_swarm(double server_time) const noexcept { return server_time + offset_; }
  bool initialised() const noexcept { return initialised_; }
  double offset() const noexcept { return offset_; }
  void reset() noexcept { initialised_ = false; }

 private:
  ClockMappingSettings settings_;
  bool initialised_ = false;
  double offset_ = 0.0;
  double last_receipt_ = 0.0;
};

}  // namespace wingswarm::mocap
