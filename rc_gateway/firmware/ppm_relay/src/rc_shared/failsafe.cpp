#include "failsafe.hpp"

namespace wingswarm {
namespace rc {

FailsafePolicy default_failsafe_policy() {
  FailsafePolicy p;
  p.hold_after_us = 100000;
  p.failsafe_after_us = 300000;
  p.arm_frames = 5;
  return p;
}

bool policy_valid(const FailsafePolicy& policy) {
  return policy.hold_after_us > 0 && policy.hold_after_us < policy.failsafe_after_us &&
         policy.failsafe_after_us < 0x80000000UL && policy.arm_frames >= 1;
}

FailsafeStateMachine::FailsafeStateMachine(const FailsafePolicy& policy,
                                           const uint16_t* failsafe_channels, uint8_t count)
    : policy_(policy),
      count_(count > kMaxChannels ? kMaxChannels : count),
      state_(LinkState::kDisarmed),
      have_input_(false),
      disarm_seen_(false),
      arm_streak_(0),
      last_input_us_(0),
      failsafe_events_(0),
      refused_arms_(0) {
  for (uint8_t i = 0; i < kMaxChannels; ++i) {
    failsafe_[i] = i < count_ ? failsafe_channels[i] : 0;
    last_[i] = failsafe_[i];
  }
}

void FailsafeStateMachine::on_fresh_input(uint32_t now_us, bool armed, const uint16_t* channels) {
  // Consecutive: the previous fresh input is recent enough that the link never went to hold.
  const bool consecutive = have_input_ && (now_us - last_input_us_) < policy_.hold_after_us;
  have_input_ = true;
  last_input_us_ = now_us;
  if (!armed) {
    state_ = LinkState::kDisarmed;
    disarm_seen_ = true;
    arm_streak_ = 0;
    return;
  }
  switch (state_) {
    case LinkState::kArmed:
    case LinkState::kHold:
      state_ = LinkState::kArmed;
      for (uint8_t i = 0; i < count_; ++i) last_[i] = channels[i];
      return;
    case LinkState::kFailsafe:
      ++refused_arms_;  // still armed on the other side: needs an explicit disarm first
      return;
    case LinkState::kDisarmed:
      if (!disarm_seen_) {
        ++refused_arms_;
        return;
      }
      arm_streak_ = consecutive && arm_streak_ < 255 ? static_cast<uint8_t>(arm_streak_ + 1) : 1;
      if (arm_streak_ >= policy_.arm_frames) {
        state_ = LinkState::kArmed;
        disarm_seen_ = false;
        arm_streak_ = 0;
        for (uint8_t i = 0; i < count_; ++i) last_[i] = channels[i];
      }
      return;
  }
}

void FailsafeStateMachine::update(uint32_t now_us) {
  if (!have_input_) return;
  const uint32_t age = now_us - last_input_us_;
  switch (state_) {
    case LinkState::kArmed:
    case LinkState::kHold:
      if (age >= policy_.failsafe_after_us) {
        state_ = LinkState::kFailsafe;
        ++failsafe_events_;
      } else if (age >= policy_.hold_after_us) {
        state_ = LinkState::kHold;
      }
      return;
    case LinkState::kDisarmed:
      if (age >= policy_.hold_after_us) arm_streak_ = 0;
      return;
    case LinkState::kFailsafe:
      return;
  }
}

void FailsafeStateMachine::trip() {
  if (state_ == LinkState::kArmed || state_ == LinkState::kHold) {
    state_ = LinkState::kFailsafe;
    ++failsafe_events_;
  }
}

}  // namespace rc
}  // namespace wingswarm
