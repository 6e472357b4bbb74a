#pragma once
// The server's clock on the swarm clock, measured as the NatNet SDK does: the client sends
// ECHOREQUEST carrying its own time, the server answers with that value and its clock at
// receipt. Each answer bounds swarm minus server time to [sent - S, received - S]; the midpoint
// is good to half the round trip. A straight line through the recent answers with the shortest
// round trips gives the offset and its drift (the two clocks' rate difference); the gateway's
// frame stamps move with that drift, so they stay right on a server whose clock runs fast or
// slow. Pure: every time is an argument.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>

namespace wingswarm::mocap {

/// Settings of an EchoClock.
struct EchoClockSettings {
  double max_round_trip = 0.05;  ///< slower answers are not used [s]
  std::size_t window = 64;       ///< answers kept for the line
  double outlier = 0.02;         ///< an answer this far off the line is not used [s]
  int restart_answers = 3;       ///< consecutive outliers that agree: the server's clock restarted
  std::size_t outstanding = 16;  ///< requests awaiting an answer, at most
};

/// What became of one ECHORESPONSE.
enum class EchoVerdict : std::uint8_t {
  kUsed,
  kUnknown,  ///< answers no request awaiting one (a repeat, a corrupted or a foreign datagram)
  kSlow,     ///< round trip longer than max_round_trip
  kOutlier,  ///< far off the line (kept aside in case the server's clock restarted)
  kRestart,  ///< used, and the line started again from the agreeing outliers
};

/// Counts of what an EchoClock did.
struct EchoClockCounters {
  std::uint64_t requests = 0;
  std::uint64_t used = 0;
  std::uint64_t unknown = 0;
  std::uint64_t slow = 0;
  std::uint64_t outliers = 0;
  std::uint64_t restarts = 0;
};

class EchoClock {
 public:
  explicit EchoClock(EchoClockSettings settings = {}) : settings_(settings) {}

  /// A request sent at swarm time `now` [s]: the value to send in it.
  std::uint64_t request(double now) noexcept;
  /// The answer to request `value`: the server's clock read `server_time` [s] on its receipt;
  /// it arrived at swarm time `now` [s].
  EchoVerdict answer(std::uint64_t value, double server_time, double now) noexcept;
  /// Forgets every answer (a new server).
  void reset() noexcept;

  /// At least two answers on the line.
  bool ready() const noexcept { return samples_.size() >= 2; }
  /// Swarm minus server time at swarm time `now` [s].
  double offset(double now) const noexcept;
  /// Rate of change of the offset [s/s]: positive when the server's clock runs slow.
  double drift() const noexcept { return drift_; }
  /// Shortest round trip among the kept answers [s] (0 before the first).
  double best_round_trip() const noexcept;
  const EchoClockCounters& counters() const noexcept { return counters_; }

 private:
  struct Sample {
    double t = 0.0;       // swarm time of the midpoint [s]
    double offset = 0.0;  // swarm - server at t [s]
    double round_trip = 0.0;
  };
  void fit() noexcept;

  EchoClockSettings settings_;
  std::map<std::uint64_t, double> outstanding_;  // value -> swarm time sent
  std::uint64_t next_ = 1;
  std::deque<Sample> samples_;
  std::deque<Sample> outliers_;  // consecutive, since the last used answer
  double t_ref_ = 0.0;
  double offset_ = 0.0;  // at t_ref_
  double drift_ = 0.0;
  EchoClockCounters counters_;
};

}  // namespace wingswarm::mocap
