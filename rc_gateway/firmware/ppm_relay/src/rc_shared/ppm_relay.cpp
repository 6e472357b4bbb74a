#include "ppm_relay.hpp"

#include <string.h>

namespace wingswarm {
namespace rc {

bool relay_settings_valid(const RelaySettings& settings) {
  if (!rules_valid(settings.rules) || !policy_valid(settings.policy)) return false;
  for (uint8_t i = 0; i < settings.rules.channel_count; ++i) {
    if (settings.safe_min[i] < kWireMinPulse || settings.safe_max[i] > kWireMaxPulse ||
        settings.safe_min[i] > settings.safe_max[i] ||
        settings.failsafe_pulses[i] < settings.safe_min[i] ||
        settings.failsafe_pulses[i] > settings.safe_max[i]) {
      return false;
    }
  }
  return settings.failsafe_pulses[settings.rules.arm_channel] <= kArmOffThreshold;
}

PpmRelay::PpmRelay(const RelaySettings& settings)
    : settings_(settings),
      decoder_(static_cast<uint16_t>(2U * settings.rules.channel_count), &PpmRelay::accept, this),
      failsafe_(settings.policy, settings.failsafe_pulses, settings.rules.channel_count),
      tx_head_(0),
      tx_count_(0) {
  memset(&parsed_, 0, sizeof(parsed_));
  memset(&frame_, 0, sizeof(frame_));
  memset(tx_, 0, sizeof(tx_));
  memset(&stats_, 0, sizeof(stats_));
}

bool PpmRelay::accept(const MspFrame& frame, void* self) {
  PpmRelay* relay = static_cast<PpmRelay*>(self);
  return parse_set_raw_rc(frame, relay->settings_.rules, &relay->parsed_) == RcFrameError::kNone;
}

void PpmRelay::receive(uint8_t byte, uint32_t now_us) {
  decoder_.push(byte);
  while (decoder_.poll(&frame_)) {
    // accept() has parsed this frame into parsed_: clamp each pulse into its safe range.
    for (uint8_t i = 0; i < parsed_.count; ++i) {
      const uint16_t lo = settings_.safe_min[i];
      const uint16_t hi = settings_.safe_max[i];
      if (parsed_.channels[i] < lo || parsed_.channels[i] > hi) {
        parsed_.channels[i] = parsed_.channels[i] < lo ? lo : hi;
        ++stats_.clamped;
      }
    }
    failsafe_.on_fresh_input(now_us, parsed_.armed, parsed_.channels);
    ++stats_.frames_applied;
    queue_ack();
  }
  failsafe_.update(now_us);
}

void PpmRelay::queue_ack() {
  uint8_t ack[kMspOverhead];
  const size_t n = encode_set_raw_rc_ack(ack, sizeof(ack));
  if (tx_count_ + n > kTxCapacity) {
    ++stats_.acks_dropped;
    return;
  }
  // Wrapped by a subtraction: a modulo of a 16-bit size_t is a slow division on the AVR.
  size_t at = tx_head_ + tx_count_;
  if (at >= kTxCapacity) at -= kTxCapacity;
  for (size_t i = 0; i < n; ++i) {
    tx_[at] = ack[i];
    if (++at == kTxCapacity) at = 0;
  }
  tx_count_ += n;
  ++stats_.acks_sent;
}

bool PpmRelay::take_tx_byte(uint8_t* byte) {
  if (tx_count_ == 0) return false;
  *byte = tx_[tx_head_];
  if (++tx_head_ == kTxCapacity) tx_head_ = 0;
  --tx_count_;
  return true;
}

bool PpmRelay::peek_tx_byte(uint8_t* byte) const {
  if (tx_count_ == 0) return false;
  *byte = tx_[tx_head_];
  return true;
}

}  // namespace rc
}  // namespace wingswarm
