#include "ppm_schedule.hpp"

namespace wingswarm {
namespace rc {

// Eight slots of the longest width, the last separator and the shortest sync fit in a frame.
static_assert(kMaxChannels * kPpmMaxSlotUs + kPpmSeparatorUs + kPpmMinSyncUs <= kPpmFrameUs,
              "PPM frame too short for the channel count");

namespace {
uint16_t clamp_slot(uint16_t us) {
  return us < kPpmMinSlotUs ? kPpmMinSlotUs : (us > kPpmMaxSlotUs ? kPpmMaxSlotUs : us);
}
}  // namespace

PpmSchedule::PpmSchedule(const uint16_t* initial, uint8_t count)
    : count_(count < 1 ? 1 : (count > kMaxChannels ? kMaxChannels : count)),
      index_(0),
      elapsed_us_(0),
      pending_ready_(false) {
  for (uint8_t i = 0; i < kMaxChannels; ++i) {
    playing_[i] = i < count_ ? clamp_slot(initial[i]) : 0;
    pending_[i] = playing_[i];
  }
}

void PpmSchedule::set_channels(const uint16_t* channels) {
  for (uint8_t i = 0; i < count_; ++i) pending_[i] = clamp_slot(channels[i]);
  pending_ready_ = true;
}

PpmSegment PpmSchedule::next() {
  PpmSegment s;
  s.frame_start = index_ == 0;
  if (s.frame_start) {
    elapsed_us_ = 0;
    if (pending_ready_) {
      for (uint8_t i = 0; i < count_; ++i) playing_[i] = pending_[i];
      pending_ready_ = false;
    }
  }
  const uint8_t slot = static_cast<uint8_t>(index_ / 2);
  s.active = (index_ % 2) == 0;
  if (s.active) {
    s.duration_us = kPpmSeparatorUs;
  } else if (slot < count_) {
    s.duration_us = static_cast<uint16_t>(playing_[slot] - kPpmSeparatorUs);
  } else {
    s.duration_us = static_cast<uint16_t>(kPpmFrameUs - elapsed_us_);  // sync gap
  }
  elapsed_us_ = static_cast<uint16_t>(elapsed_us_ + s.duration_us);
  index_ = static_cast<uint8_t>(index_ + 1);
  if (index_ >= 2 * (count_ + 1)) index_ = 0;
  return s;
}

}  // namespace rc
}  // namespace wingswarm
