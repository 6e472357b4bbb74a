#include "rc_frame.hpp"

namespace wingswarm {
namespace rc {

bool rules_valid(const RcFrameRules& rules) {
  return rules.channel_count >= 1 && rules.channel_count <= kMaxChannels &&
         rules.arm_channel < rules.channel_count;
}

size_t encode_set_raw_rc(const uint16_t* channels, uint8_t count, uint8_t* out, size_t capacity) {
  if (count == 0 || count > kMaxChannels) return 0;
  uint8_t payload[2 * kMaxChannels];
  for (uint8_t i = 0; i < count; ++i) {
    payload[2 * i] = static_cast<uint8_t>(channels[i] & 0xFFU);
    payload[2 * i + 1] = static_cast<uint8_t>(channels[i] >> 8);
  }
  return msp_encode(MspDirection::kRequest, 0, kMspSetRawRc, payload,
                    static_cast<uint16_t>(2U * count), out, capacity);
}

RcFrameError parse_set_raw_rc(const MspFrame& frame, const RcFrameRules& rules, RcFrame* out) {
  if (frame.direction != MspDirection::kRequest) return RcFrameError::kNotARequest;
  if (frame.command != kMspSetRawRc) return RcFrameError::kWrongCommand;
  if (!rules_valid(rules) || frame.size != 2U * rules.channel_count) {
    return RcFrameError::kWrongSize;
  }
  for (uint8_t i = 0; i < rules.channel_count; ++i) {
    const uint16_t pulse =
        static_cast<uint16_t>(frame.payload[2 * i] | (frame.payload[2 * i + 1] << 8));
    if (pulse < kWireMinPulse || pulse > kWireMaxPulse) return RcFrameError::kPulseOutOfRange;
    out->channels[i] = pulse;
  }
  for (uint8_t i = rules.channel_count; i < kMaxChannels; ++i) out->channels[i] = 0;
  const uint16_t arm = out->channels[rules.arm_channel];
  if (arm > kArmOffThreshold && arm < kArmOnThreshold) return RcFrameError::kArmAmbiguous;
  out->count = rules.channel_count;
  out->armed = arm >= kArmOnThreshold;
  return RcFrameError::kNone;
}

size_t encode_set_raw_rc_ack(uint8_t* out, size_t capacity) {
  return msp_encode(MspDirection::kReply, 0, kMspSetRawRc, nullptr, 0, out, capacity);
}

}  // namespace rc
}  // namespace wingswarm
