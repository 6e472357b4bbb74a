#include "wingswarm/rc/link_monitor.hpp"

namespace wingswarm::rc {

namespace {
constexpr std::size_t kMaxWaiting = 64;  // frames in flight kept at most (older ones are lost)
}

LinkMonitor::LinkMonitor(std::uint64_t ack_timeout_us) : timeout_us_(ack_timeout_us) {}

void LinkMonitor::expire(std::uint64_t now_us) {
  // Times are monotonic; a send time "after" now_us would only come from a caller's mix-up and
  // is kept rather than counted lost.
  while (!waiting_.empty() &&
         ((now_us > waiting_.front() && now_us - waiting_.front() > timeout_us_) ||
          waiting_.size() > kMaxWaiting)) {
    waiting_.pop_front();
    ++lost_;
  }
}

void LinkMonitor::on_sent(std::uint64_t now_us) {
  ++sent_;
  waiting_.push_back(now_us);
  expire(now_us);
}

bool LinkMonitor::on_ack(std::uint64_t now_us) {
  expire(now_us);
  if (waiting_.empty()) {
    ++unmatched_;
    return false;
  }
  rtt_us_ = now_us > waiting_.front() ? now_us - waiting_.front() : 0;
  waiting_.pop_front();
  last_ack_us_ = now_us;
  ++acknowledged_;
  return true;
}

}  // namespace wingswarm::rc
