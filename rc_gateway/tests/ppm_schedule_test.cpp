// The PPM waveform the relay plays through Timer1's output compare: 22.5 ms frames, 300 us
// separators, slots equal to the pulse widths, new channels only at a frame start.

#include "rc_shared/ppm_schedule.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

struct Frame {
  std::vector<std::uint16_t> slots;  // leading edge to leading edge of separators [us]
  std::uint32_t period = 0;          // [us]
  std::uint16_t sync = 0;            // [us]
  bool separators_ok = true;
  bool alternates = true;
};

// Plays one frame of segments (the schedule must be at a frame start).
Frame play_frame(PpmSchedule& s) {
  Frame f;
  bool level = false;
  std::uint32_t slot_start = 0;
  const int segments = 2 * (s.count() + 1);
  for (int i = 0; i < segments; ++i) {
    const PpmSegment seg = s.next();
    if ((i == 0) != seg.frame_start) f.alternates = false;
    if (i > 0 && seg.active == level) f.alternates = false;
    level = seg.active;
    if (seg.active) {
      if (seg.duration_us != kPpmSeparatorUs) f.separators_ok = false;
      if (i > 0) f.slots.push_back(static_cast<std::uint16_t>(f.period - slot_start));
      slot_start = f.period;
    } else if (i == segments - 1) {
      f.sync = seg.duration_us;
    }
    f.period += seg.duration_us;
  }
  return f;
}

TEST(RcPpmSchedule, EveryFrameLasts22500usWithSlotsEqualToThePulses) {
  std::mt19937 rng(8);
  for (std::uint8_t count = 1; count <= kMaxChannels; ++count) {
    std::vector<std::uint16_t> pulses(count, 1500);
    PpmSchedule s(pulses.data(), count);
    for (int frame = 0; frame < 50; ++frame) {
      for (auto& p : pulses)
        p = static_cast<std::uint16_t>(testing::uniform(rng, kPpmMinSlotUs, kPpmMaxSlotUs));
      s.set_channels(pulses.data());
      const Frame f = play_frame(s);
      ASSERT_EQ(f.period, kPpmFrameUs) << "count " << int{count};
      ASSERT_EQ(f.slots, pulses);
      ASSERT_TRUE(f.separators_ok);
      ASSERT_TRUE(f.alternates);
      ASSERT_GE(f.sync, kPpmMinSyncUs);
    }
  }
}

TEST(RcPpmSchedule, EightLongestSlotsStillLeaveTheMinimumSyncGap) {
  std::vector<std::uint16_t> pulses(kMaxChannels, kPpmMaxSlotUs);
  PpmSchedule s(pulses.data(), kMaxChannels);
  const Frame f = play_frame(s);
  EXPECT_EQ(f.period, kPpmFrameUs);
  EXPECT_EQ(f.sync, kPpmFrameUs - kMaxChannels * kPpmMaxSlotUs - kPpmSeparatorUs);
  EXPECT_GE(f.sync, kPpmMinSyncUs);
}

TEST(RcPpmSchedule, NewChannelsTakeEffectOnlyAtTheNextFrameStart) {
  std::vector<std::uint16_t> a = {1000, 1100, 1200, 1300};
  std::vector<std::uint16_t> b = {2000, 1900, 1800, 1700};
  PpmSchedule s(a.data(), 4);
  s.next();
  s.next();
  s.next();  // mid-frame
  s.set_channels(b.data());
  // The rest of this frame still plays a: idle parts of slots 1..3 are a's widths - 300 us.
  std::vector<std::uint16_t> rest;
  for (int i = 3; i < 10; ++i) rest.push_back(s.next().duration_us);
  EXPECT_EQ(rest[0], 1100 - kPpmSeparatorUs);
  EXPECT_EQ(rest[2], 1200 - kPpmSeparatorUs);
  EXPECT_EQ(rest[4], 1300 - kPpmSeparatorUs);
  EXPECT_EQ(play_frame(s).slots, b);
}

TEST(RcPpmSchedule, OutOfRangePulsesAreClampedNeverBreakingTheFrame) {
  std::vector<std::uint16_t> wild = {0, 65535, 799, 2201, 1500};
  PpmSchedule s(wild.data(), 5);
  const Frame f = play_frame(s);
  EXPECT_EQ(f.period, kPpmFrameUs);
  EXPECT_EQ(f.slots, (std::vector<std::uint16_t>{kPpmMinSlotUs, kPpmMaxSlotUs, kPpmMinSlotUs,
                                                 kPpmMaxSlotUs, 1500}));
}

TEST(RcPpmSchedule, ChannelCountIsClampedToOneToEight) {
  std::vector<std::uint16_t> pulses(10, 1500);
  EXPECT_EQ(PpmSchedule(pulses.data(), 0).count(), 1);
  EXPECT_EQ(PpmSchedule(pulses.data(), 10).count(), kMaxChannels);
}

}  // namespace
}  // namespace wingswarm::rc
