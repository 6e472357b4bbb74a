#pragma once
// Maps a motion-capture server's clock onto the swarm clock without a clock-sync protocol.
// Each packet gives one bound: offset <= receipt time - server transmit time (the network delay is
// never negative). The estimate is the smallest bound seen, allowed to creep up at max_drift so
// that clock drift and a rare fast packet do not pin it for ever; a jump of more than
// reset_threshold (a restarted server) starts again. Each bound is taken with the one before it,
// the larger of the two: a single packet with a corrupted transmit time cannot pin every later
// stamp (it would take two in a row). Where the two clocks' drift is known (NatNet's
// echo measures it) the estimate moves with it as well, so a server clock that runs slow by more
// than max_drift is followed too.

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
  void reset() noexcept { initialised_ = false; }

 private:
  ClockMappingSettings settings_;
  bool initialised_ = false;
  double offset_ = 0.0;
  double last_receipt_ = 0.0;
  double previous_bound_ = 0.0;  // of the packet before
};

}  // namespace wingswarm::mocap
