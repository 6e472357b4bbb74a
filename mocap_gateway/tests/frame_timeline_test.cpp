// The stream's time base: frames on it pass, repeats and corrupted numbers or times do not, and
// only a base that has gone quiet gives way to a new one (seeded random corruption).

#include "frame_timeline.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

namespace wingswarm::mocap {
namespace {

constexpr double kPeriod = 0.01;

// Frame k of a 100 Hz stream, 1000 s into the server's clock, received 4 ms after it was true.
struct Frame {
  std::int64_t n;
  double s;
  double r;
};
Frame frame(std::int64_t k, double clock_start = 1000.0) {
  return {162734 + k, clock_start + kPeriod * static_cast<double>(k), 50.0 + kPeriod * k + 0.004};
}

TEST(FrameTimeline, ConfirmsABaseThenAcceptsEveryFrameOnIt) {
  FrameTimeline t;
  EXPECT_EQ(t.check(frame(0).n, frame(0).s, frame(0).r), FrameVerdict::kAcquiring);
  EXPECT_EQ(t.check(frame(1).n, frame(1).s, frame(1).r), FrameVerdict::kAcquiring);
  EXPECT_EQ(t.check(frame(2).n, frame(2).s, frame(2).r), FrameVerdict::kNewBase);
  for (int k = 3; k < 100; ++k) {
    // A frame lost on the way (k = 50) leaves a gap of two periods: still on the base.
    if (k == 50) continue;
    ASSERT_EQ(t.check(frame(k).n, frame(k).s, frame(k).r), FrameVerdict::kAccepted) << k;
  }
  EXPECT_NEAR(t.period(), kPeriod, 1e-12);
  EXPECT_NEAR(t.line_time(frame(70).n), frame(70).s, 1e-9);
  EXPECT_EQ(t.check(frame(99).n, frame(99).s, frame(99).r + 0.01), FrameVerdict::kOld);
}

TEST(FrameTimeline, CorruptedNumbersAndTimesAreDroppedAndNeverMoveTheBase) {
  // GIVEN a base, WHEN every good frame is followed by copies of it with a number or a time
  // corrupted at random (seeded), THEN every good frame is accepted and no copy is
  FrameTimeline t;
  for (int k = 0; k < 3; ++k) t.check(frame(k).n, frame(k).s, frame(k).r);
  std::mt19937_64 rng(7);
  int dropped = 0;
  for (int k = 3; k < 2000; ++k) {
    const Frame f = frame(k);
    ASSERT_EQ(t.check(f.n, f.s, f.r), FrameVerdict::kAccepted) << k;
    for (int copy = 0; copy < 3; ++copy) {
      Frame c = f;
      const int byte = static_cast<int>(rng() % 8);
      if (rng() % 2 == 0) {
        c.n ^= static_cast<std::int64_t>(1 + rng() % 255) << (8 * (byte % 4));
      } else {
        std::uint64_t bits = 0;
        std::memcpy(&bits, &c.s, 8);
        bits ^= (1 + rng() % 255) << (8 * byte);
        std::memcpy(&c.s, &bits, 8);
      }
      c.r += 0.001 * static_cast<double>(copy);
      const FrameVerdict v = t.check(c.n, c.s, c.r);
      // A flip in the lowest mantissa bytes leaves the time on the line: an old frame, dropped.
      ASSERT_TRUE(v == FrameVerdict::kImplausible || v == FrameVerdict::kOld)
          << "frame " << k << " copy " << copy << " verdict " << static_cast<int>(v);
      ++dropped;
    }
  }
  EXPECT_EQ(t.counters().new_bases, 1u);
  EXPECT_EQ(t.counters().implausible + t.counters().old, static_cast<std::uint64_t>(dropped));
}

TEST(FrameTimeline, AServerClockThatStartsOverBecomesTheNewBaseOnceTheOldOneIsQuiet) {
  FrameTimeline t;
  for (int k = 0; k < 20; ++k) t.check(frame(k).n, frame(k).s, frame(k).r);
  // Frames numbered and timed from 0 again, received right after.
  const double r0 = frame(20).r;
  int accepted_at = -1;
  for (int k = 0; k < 30 && accepted_at < 0; ++k) {
    const FrameVerdict v = t.check(k, 0.5 + kPeriod * k, r0 + kPeriod * k);
    if (v == FrameVerdict::kNewBase) accepted_at = k;
  }
  // The old base goes quiet base_timeout (0.1 s) after its last frame, nine frames into the new
  // clock; by then the new one has long been confirmed.
  EXPECT_GE(accepted_at, 9);
  EXPECT_LE(accepted_at, 10);
  EXPECT_EQ(t.check(40, 0.5 + kPeriod * 40, r0 + kPeriod * 40), FrameVerdict::kAccepted);
}

}  // namespace
}  // namespace wingswarm::mocap
