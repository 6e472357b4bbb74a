#pragma once
// What an agent measures of each peer's plans as they arrive: the link's loss (gaps in the
// count of trajectory samples the peer sent, every copy of a plan counted), the plans missed
// altogether (gaps in the plan numbers: no copy arrived), how old the newest is by its own stamp,
// and how many came out of order. Pure bookkeeping, no DDS: the agent executable feeds it every
// sample it receives.

#include <cstdint>
#include <map>
#include <vector>

#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::agent {

struct PeerLink {
  core::AgentId id = 0;
  std::uint64_t received = 0;      ///< samples received (every copy)
  std::uint64_t missed = 0;        ///< samples the peer sent that did not arrive (count gaps)
  std::uint64_t out_of_order = 0;  ///< samples older than one already received
  std::uint64_t old = 0;           ///< samples of a plan number below the newest (late, replayed)
  std::uint64_t plans = 0;         ///< distinct plans received
  std::uint64_t plans_missed = 0;  ///< plan numbers skipped: not one copy arrived
  std::uint32_t last_count = 0;    ///< the peer's send count of the newest sample
  std::uint32_t last_sequence = 0; ///< the newest plan number
  double newest_stamp = 0.0;       ///< publication stamp of the newest plan [s]
  /// Fraction of the peer's samples that did not arrive: the link's loss [-].
  double loss() const {
    const double n = static_cast<double>(received + missed);
    return n > 0.0 ? static_cast<double>(missed) / n : 0.0;
  }
  /// Fraction of the peer's plans of which no copy arrived [-].
  double plan_loss() const {
    const double n = static_cast<double>(plans + plans_missed);
    return n > 0.0 ? static_cast<double>(plans_missed) / n : 0.0;
  }
  double age(double now) const { return now - newest_stamp; }  ///< [s]
};

class PeerLinks {
 public:
  /// What a received sample is, judged on its plan number and publication stamp.
  enum class Arrival {
    kNew,   ///< a newer plan than any held: to be used
    kCopy,  ///< a copy of the newest plan (plan_copies): dropped
    kOld,   ///< older than one already received (late, or replayed): dropped
  };

  /// One sample received from `peer`: its plan number, publication stamp and the peer's count of
  /// samples sent.
  Arrival on_plan(core::AgentId peer, std::uint32_t sequence, double stamp, std::uint32_t count) {
    PeerLink& l = links_[peer];
    l.id = peer;
    ++l.received;
    if (l.received == 1) {
      l.last_count = count;
      l.last_sequence = sequence;
      l.newest_stamp = stamp;
      l.plans = 1;
      return Arrival::kNew;
    }
    if (count > l.last_count) {
      l.missed += count - l.last_count - 1;
      l.last_count = count;
    } else if (count < l.last_count) {
      // Late, not lost: it fills a gap counted when a newer one came first.
      ++l.out_of_order;
      if (l.missed > 0) --l.missed;
    }
    Arrival a = Arrival::kNew;
    if (sequence > l.last_sequence) {
      l.plans_missed += sequence - l.last_sequence - 1;
      l.last_sequence = sequence;
      ++l.plans;
    } else if (sequence == l.last_sequence) {
      // The same plan number again: a copy, or the plan published anew after a failed solve
      // (a newer stamp), or an older publication of it replayed.
      if (stamp == l.newest_stamp) a = Arrival::kCopy;
      else if (stamp < l.newest_stamp) a = Arrival::kOld;
      if (a == Arrival::kOld) ++l.old;
    } else {
      a = Arrival::kOld;  // an older plan: late, or replayed
      ++l.old;
      if (l.plans_missed > 0) {
        --l.plans_missed;
        ++l.plans;
      }
    }
    if (stamp > l.newest_stamp) l.newest_stamp = stamp;
    return a;
  }
  std::vector<PeerLink> links() const {
    std::vector<PeerLink> out;
    for (const auto& [id, l] : links_) out.push_back(l);
    return out;
  }
  const PeerLink* link(core::AgentId peer) const {
    const auto it = links_.find(peer);
    return it == links_.end() ? nullptr : &it->second;
  }

 private:
  std::map<core::AgentId, PeerLink> links_;
};

}  // namespace wingswarm::agent
