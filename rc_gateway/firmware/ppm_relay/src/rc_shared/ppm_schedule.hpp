#ifndef WINGSWARM_RC_SHARED_PPM_SCHEDULE_HPP
#define WINGSWARM_RC_SHARED_PPM_SCHEDULE_HPP
// The PPM waveform as a sequence of segments, for a timer's output-compare unit to play back:
// per channel a separator pulse (active level) then the rest of its slot (idle level); one more
// separator; then the sync gap (idle) that fills the frame. Slot = time between leading edges of
// consecutive separators = the channel's pulse width. Levels strictly alternate, starting with a
// separator at the frame start. New channels take effect only at a frame start. Plain C++11.

#include <stdint.h>

#include "rc_frame.hpp"

namespace wingswarm {
namespace rc {

const uint16_t kPpmFrameUs = 22500;    ///< frame period [us]
const uint16_t kPpmSeparatorUs = 300;  ///< separator pulse [us]
const uint16_t kPpmMinSlotUs = 800;    ///< slots are clamped to [800, 2200] [us]
const uint16_t kPpmMaxSlotUs = 2200;
const uint16_t kPpmMinSyncUs = 3000;  ///< the sync gap is at least this long [us]

/// One segment of the waveform: the output holds one level for `duration_us`.
struct PpmSegment {
  bool active;           ///< true: separator level (the pulse), false: idle level
  uint16_t duration_us;  ///< [us]
  bool frame_start;      ///< the first segment of a frame
};

class PpmSchedule {
 public:
  /// @param count channels per frame, 1..kMaxChannels (clamped); starts with `initial` pulses.
  PpmSchedule(const uint16_t* initial, uint8_t count);

  /// Channels for the next frame [us], clamped to [kPpmMinSlotUs, kPpmMaxSlotUs]. Not interrupt
  /// safe: on a microcontroller call it with interrupts disabled.
  void set_channels(const uint16_t* channels);
  /// The segment that starts now; call once per output-compare edge.
  PpmSegment next();

  uint8_t count() const { return count_; }
  /// Pulses of the frame being played [us].
  const uint16_t* playing() const { return playing_; }

 private:
  uint8_t count_;
  uint8_t index_;  ///< segment index inside the frame, 0 .. 2 * (count + 1) - 1
  uint16_t elapsed_us_;
  bool pending_ready_;
  uint16_t pending_[kMaxChannels];
  uint16_t playing_[kMaxChannels];
};

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_PPM_SCHEDULE_HPP
