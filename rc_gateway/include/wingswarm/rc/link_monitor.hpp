#pragma once
// Link health from the relay's acknowledgements. Acknowledgements carry no sequence number, so
// each one is matched to the oldest frame still waiting; frames waiting longer than the timeout
// count as lost, which keeps one lost acknowledgement from skewing later round trips.

#include <cstdint>
#include <deque>
#include <optional>

namespace wingswarm::rc {

class LinkMonitor {
 public:
  /// @param ack_timeout_us a frame not acknowledged within this is lost [us]
  explicit LinkMonitor(std::uint64_t ack_timeout_us);

  void on_sent(std::uint64_t now_us);
  /// An acknowledgement arrived; false if no frame was waiting for it (counted).
  bool on_ack(std::uint64_t now_us);

  std::uint64_t frames_sent() const { return sent_; }
  std::uint64_t frames_acknowledged() const { return acknowledged_; }
  std::uint64_t frames_lost() const { return lost_; }
  std::uint64_t unmatched_acks() const { return unmatched_; }
  /// Last request-to-acknowledgement time [us], if any.
  std::optional<std::uint64_t> round_trip_us() const { return rtt_us_; }
  /// Time of the last acknowledgement [us], if any.
  std::optional<std::uint64_t> last_ack_us() const { return last_ack_us_; }

 private:
  void expire(std::uint64_t now_us);

  std::uint64_t timeout_us_;
  std::deque<std::uint64_t> waiting_;  ///< send times of frames not yet acknowledged [us]
  std::uint64_t sent_ = 0;
  std::uint64_t acknowledged_ = 0;
  std::uint64_t lost_ = 0;
  std::uint64_t unmatched_ = 0;
  std::optional<std::uint64_t> rtt_us_;
  std::optional<std::uint64_t> last_ack_us_;
};

}  // namespace wingswarm::rc
