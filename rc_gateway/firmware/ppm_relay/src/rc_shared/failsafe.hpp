#ifndef WINGSWARM_RC_SHARED_FAILSAFE_HPP
#define WINGSWARM_RC_SHARED_FAILSAFE_HPP
// The failsafe policy both ends of the RC link enforce, as one state machine:
//   - it starts disarmed and outputs the failsafe channels;
//   - arming needs a fresh disarmed input, then `arm_frames` consecutive fresh armed inputs
//     (consecutive: no gap of hold_after_us or more between them);
//   - armed: outputs the latest fresh channels; no fresh input for hold_after_us -> hold (keeps
//     the last channels); for failsafe_after_us -> failsafe (failsafe channels, counted);
//   - a fresh input in hold returns to armed; in failsafe it does not: only a fresh disarmed
//     input (-> disarmed) and then a new arming sequence leave it (the explicit re-arm);
//   - a fresh disarmed input disarms at once, from any state.
// Time is an argument: a free-running u32 microsecond counter; differences are taken modulo
// 2^32, so update() must be called at least every 2^31 us (35 min). Plain C++11.

#include <stdint.h>

#include "rc_frame.hpp"

namespace wingswarm {
namespace rc {

/// Values match msg::RcLinkState.
enum class LinkState : uint8_t {
  kDisarmed = 0,
  kArmed = 1,     ///< forwarding fresh input
  kHold = 2,      ///< no fresh input: holding the last channels
  kFailsafe = 3,  ///< failsafe channels until re-armed
};

/// Timings of the policy.
struct FailsafePolicy {
  uint32_t hold_after_us;      ///< no fresh input for this long: hold [us] (default 100 ms)
  uint32_t failsafe_after_us;  ///< no fresh input for this long: failsafe [us] (default 300 ms)
  uint8_t arm_frames;          ///< consecutive fresh armed inputs needed to arm, >= 1
};

/// The policy of protocols.md: hold after 100 ms, failsafe after 300 ms, arm after 5 frames.
FailsafePolicy default_failsafe_policy();
/// True if 0 < hold_after < failsafe_after and arm_frames >= 1.
bool policy_valid(const FailsafePolicy& policy);

class FailsafeStateMachine {
 public:
  /// @param failsafe_channels `count` pulses [us] output when disarmed or in failsafe
  ///        (throttle off, surfaces neutral or glide trim, arm channel low).
  FailsafeStateMachine(const FailsafePolicy& policy, const uint16_t* failsafe_channels,
                       uint8_t count);

  /// A fresh input at now_us: `armed` from its arm flag, `channels` its `count` pulses [us].
  void on_fresh_input(uint32_t now_us, bool armed, const uint16_t* channels);
  /// Lets time pass: moves to hold or failsafe when input is missing.
  void update(uint32_t now_us);
  /// Enters failsafe now from armed or hold (e.g. the gateway lost its relay); counted.
  void trip();

  LinkState state() const { return state_; }
  /// The channels to output now [us] (count() entries).
  const uint16_t* output() const {
    return (state_ == LinkState::kArmed || state_ == LinkState::kHold) ? last_ : failsafe_;
  }
  uint8_t count() const { return count_; }
  const uint16_t* failsafe_channels() const { return failsafe_; }
  /// Times the machine entered failsafe.
  uint32_t failsafe_events() const { return failsafe_events_; }
  /// Armed inputs ignored because no disarmed input had been seen (arming refused).
  uint32_t refused_arms() const { return refused_arms_; }
  /// Consecutive fresh armed inputs counted towards arming.
  uint8_t arm_streak() const { return arm_streak_; }
  const FailsafePolicy& policy() const { return policy_; }

 private:
  FailsafePolicy policy_;
  uint8_t count_;
  uint16_t failsafe_[kMaxChannels];
  uint16_t last_[kMaxChannels];
  LinkState state_;
  bool have_input_;
  bool disarm_seen_;
  uint8_t arm_streak_;
  uint32_t last_input_us_;
  uint32_t failsafe_events_;
  uint32_t refused_arms_;
};

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_FAILSAFE_HPP
