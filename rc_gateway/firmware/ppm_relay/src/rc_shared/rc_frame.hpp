#ifndef WINGSWARM_RC_SHARED_RC_FRAME_HPP
#define WINGSWARM_RC_SHARED_RC_FRAME_HPP
// MSP_SET_RAW_RC payloads (n x u16 LE pulse widths [us]) and the rules both ends apply to them:
// the wire range, the arm channel and its thresholds. Plain C++11 (host and avr-gcc).

#include <stddef.h>
#include <stdint.h>

#include "msp.hpp"

namespace wingswarm {
namespace rc {

const uint8_t kMaxChannels = 8;          ///< PPM fits 6 to 8 channels in a 22.5 ms frame
const uint16_t kWireMinPulse = 800;      ///< a pulse below this on the wire marks a bad frame [us]
const uint16_t kWireMaxPulse = 2200;     ///< a pulse above this on the wire marks a bad frame [us]
const uint16_t kArmedPulse = 2000;       ///< what the gateway sends on the arm channel when armed
const uint16_t kDisarmedPulse = 1000;    ///< ... and when not armed [us]
const uint16_t kArmOnThreshold = 1750;   ///< arm channel >= this: arm requested [us]
const uint16_t kArmOffThreshold = 1250;  ///< arm channel <= this: disarmed; between: bad frame

/// The layout both ends agree on.
struct RcFrameRules {
  uint8_t channel_count;  ///< channels per frame, 1..kMaxChannels
  uint8_t arm_channel;    ///< index of the arm channel, < channel_count
};

/// A parsed MSP_SET_RAW_RC frame.
struct RcFrame {
  uint16_t channels[kMaxChannels];  ///< [us]; entries >= count are unused
  uint8_t count;
  bool armed;  ///< the arm channel asks for armed
};

/// Why a frame was refused.
enum class RcFrameError : uint8_t {
  kNone = 0,
  kNotARequest,      ///< direction is not '<'
  kWrongCommand,     ///< not MSP_SET_RAW_RC
  kWrongSize,        ///< size != 2 x channel_count
  kPulseOutOfRange,  ///< a pulse outside [kWireMinPulse, kWireMaxPulse]
  kArmAmbiguous,     ///< arm channel between the two thresholds
};

/// True if the rules are usable (1 <= count <= kMaxChannels, arm channel inside).
bool rules_valid(const RcFrameRules& rules);

/// Writes an MSP_SET_RAW_RC request; returns its length [bytes] or 0 if it does not fit or
/// count is 0 or above kMaxChannels.
size_t encode_set_raw_rc(const uint16_t* channels, uint8_t count, uint8_t* out, size_t capacity);

/// Checks a decoded frame against the rules and fills `out` (left unspecified on error).
RcFrameError parse_set_raw_rc(const MspFrame& frame, const RcFrameRules& rules, RcFrame* out);

/// Writes the acknowledgement of one MSP_SET_RAW_RC (an empty reply); returns its length.
size_t encode_set_raw_rc_ack(uint8_t* out, size_t capacity);

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_RC_FRAME_HPP
