#pragma once
// Which frames of a NatNet stream to believe. A camera system numbers its frames and stamps them
// on its own clock, one period apart: a frame's number and server time move together, and both
// move with the time the frames take to arrive. A datagram corrupted on the way that still
// parses almost never keeps that relation (its number or its time would have to change by the
// same number of periods), so it is dropped and counted. The stream's time base changes (a
// server restart, a clock that starts over) only when the current base has gone quiet and the
// new one has shown itself in several consistent frames, so no flood of bad frames can move it
// while the real stream flows. Pure: every time is an argument.

#include <array>
#include <cstdint>

namespace wingswarm::mocap {

/// Settings of a FrameTimeline.
struct FrameTimelineSettings {
  double period_tolerance = 0.1;  ///< a frame's time may be off its number's by this [periods]
  double max_lead = 0.25;         ///< server time may run ahead of or behind receipt by this [s]
  int confirm_frames = 3;         ///< consistent frames that establish a time base
  double base_timeout = 0.1;      ///< a base silent this long [s of receipt] may be replaced
  double min_period = 1e-4;       ///< shortest plausible frame period [s] (10 kHz)
  double max_period = 1.0;        ///< longest plausible frame period [s]
};

/// What became of one frame.
enum class FrameVerdict : std::uint8_t {
  kAccepted,     ///< on the current time base
  kNewBase,      ///< accepted, and its time base replaces the previous one (or is the first)
  kOld,          ///< on the current base but not newer than its latest frame (a repeat)
  kImplausible,  ///< number and time disagree with the base and with each other
  kAcquiring,    ///< no time base yet: kept as a candidate until confirm_frames agree
};

/// Frames judged, by verdict.
struct FrameTimelineCounters {
  std::uint64_t accepted = 0;  ///< kAccepted and kNewBase
  std::uint64_t new_bases = 0;
  std::uint64_t old = 0;
  std::uint64_t implausible = 0;
  std::uint64_t acquiring = 0;
};

class FrameTimeline {
 public:
  explicit FrameTimeline(FrameTimelineSettings settings = {}) : settings_(settings) {}

  /// Judges frame `number` with server time `server_time` [s], received at `receipt` [s].
  FrameVerdict check(std::int64_t number, double server_time, double receipt) noexcept;
  /// Forgets the time base (a new connection): the next frames must establish one.
  void reset() noexcept;

  bool has_base() const noexcept { return has_base_; }
  /// Frame period of the base [s] (0 before its second frame).
  double period() const noexcept;
  /// Server time of frame `number` on the base's line: first time + periods since [s]. The
  /// frames' own times agree with it to period_tolerance; a frame's differences and stamp come
  /// from this line, so that a time off by less than the tolerance moves nothing.
  double line_time(std::int64_t number) const noexcept;
  const FrameTimelineCounters& counters() const noexcept { return counters_; }

 private:
  // Consecutive consistent frames: the first and the latest.
  struct Chain {
    std::int64_t first_n = 0, last_n = 0;
    double first_s = 0.0, last_s = 0.0, last_r = 0.0;
    int frames = 0;
    double period() const noexcept;
  };
  bool extends(const Chain& c, std::int64_t n, double s, double r) const noexcept;
  bool on_line_before(const Chain& c, std::int64_t n, double s) const noexcept;
  static void append(Chain& c, std::int64_t n, double s, double r) noexcept;

  FrameTimelineSettings settings_;
  bool has_base_ = false;
  Chain base_;
  std::array<Chain, 4> candidates_{};  // frames == 0: unused
  FrameTimelineCounters counters_;
};

}  // namespace wingswarm::mocap
