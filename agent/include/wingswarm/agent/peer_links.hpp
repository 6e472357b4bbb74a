#pragma once
// What an agent measures of each peer's plans as they arrive: how many, how many were missed
// (gaps in the sequence numbers), how old the newest is by its own stamp, and how many came out
// of order. Pure bookkeeping, no DDS: the agent executable feeds it every plan it receives.

#include <cstdint>
#include <map>
#include <vector>

#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::agent {

struct PeerLink {
  core::AgentId id = 0;
  std::uint64_t received = 0;      ///< plans received (repeats of one number included)
  std::uint64_t missed = 0;        ///< numbers skipped and not received late
  std::uint64_t out_of_order = 0;  ///< plans older than one already received
  std::uint32_t last_sequence = 0;
  double newest_stamp = 0.0;       ///< publication stamp of the newest plan [s]
  /// Fraction of the peer's plans that did not arrive [-].
  double loss() const {
    const double n = static_cast<double>(received + missed);
    return n > 0.0 ? static_cast<double>(missed) / n : 0.0;
  }
  double age(double now) const { return now - newest_stamp; }  ///< [s]
};

class PeerLinks {
 public:
  /// One plan received from `peer`.
  void on_plan(core::AgentId peer, std::uint32_t sequence, double stamp) {
    PeerLink& l = links_[peer];
    l.id = peer;
    ++l.received;
    if (l.received == 1) {
      l.last_sequence = sequence;
      l.newest_stamp = stamp;
      return;
    }
    if (sequence > l.last_sequence) {
      l.missed += sequence - l.last_sequence - 1;
      l.last_sequence = sequence;
    } else if (sequence < l.last_sequence) {
      // Late, not lost: it fills a gap counted when a newer one came first.
      ++l.out_of_order;
      if (l.missed > 0) --l.missed;
    }
    if (stamp > l.newest_stamp) l.newest_stamp = stamp;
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
