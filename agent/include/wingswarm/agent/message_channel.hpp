#pragma once
// The delay model of `MessageSettings`, drawn per message from a seeded engine: lost with
// probability `loss`, else delivered after delay + U(0, jitter), plus reorder_hold with
// probability `reorder` (which makes it arrive after later messages). The one-process simulator
// draws every (plan, receiver) message from it; a distributed agent draws the extra delay of its
// receive path (loss 0: there the network itself drops).

#include <random>

#include "wingswarm/agent/swarm_config.hpp"

namespace wingswarm::agent {

class MessageChannel {
 public:
  struct Draw {
    bool lost = false;
    bool held_back = false;
    double delay = 0.0;  ///< [s]; meaningless if lost
  };

  MessageChannel(const MessageSettings& settings, std::mt19937_64 rng)
      : settings_(settings), rng_(rng), lost_(settings.loss), held_back_(settings.reorder) {}

  /// One message's fate. The draws come in a fixed order (loss, jitter, hold) for a seed.
  Draw draw() {
    Draw d;
    if (lost_(rng_)) {
      d.lost = true;
      return d;
    }
    d.delay = settings_.delay + settings_.jitter * jitter_(rng_);
    if (held_back_(rng_)) {
      d.delay += settings_.reorder_hold;
      d.held_back = true;
    }
    return d;
  }
  /// Whether the channel adds anything at all (a distributed agent skips its queue otherwise).
  bool active() const {
    return settings_.loss > 0.0 || settings_.delay > 0.0 || settings_.jitter > 0.0 ||
           settings_.reorder > 0.0;
  }

 private:
  MessageSettings settings_;
  std::mt19937_64 rng_;
  std::bernoulli_distribution lost_, held_back_;
  std::uniform_real_distribution<double> jitter_{0.0, 1.0};
};

}  // namespace wingswarm::agent
