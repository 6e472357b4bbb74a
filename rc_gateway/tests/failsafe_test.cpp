// The shared failsafe state machine (gateway and relay) on an injected clock: arming sequence,
// hold after 100 ms, failsafe after 300 ms, recovery only through an explicit re-arm.

#include "rc_shared/failsafe.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace wingswarm::rc {
namespace {

constexpr std::uint8_t kCount = 5;
constexpr std::uint16_t kFailsafe[kCount] = {1000, 1500, 1450, 1500, kDisarmedPulse};
constexpr std::uint16_t kFlying[kCount] = {1600, 1700, 1300, 1550, kArmedPulse};
constexpr std::uint16_t kOther[kCount] = {1650, 1200, 1350, 1500, kArmedPulse};
constexpr std::uint32_t kFrame = 20000;  // 50 Hz [us]

std::vector<std::uint16_t> out(const FailsafeStateMachine& m) {
  return {m.output(), m.output() + m.count()};
}
std::vector<std::uint16_t> vec(const std::uint16_t* p) { return {p, p + kCount}; }

// Feeds a disarmed input then `arm_frames` armed inputs at 50 Hz from t; returns the last time.
std::uint32_t arm(FailsafeStateMachine& m, std::uint32_t t) {
  m.on_fresh_input(t, false, kFailsafe);
  for (int i = 0; i < m.policy().arm_frames; ++i) {
    t += kFrame;
    m.update(t);
    m.on_fresh_input(t, true, kFlying);
  }
  return t;
}

class RcFailsafeTest : public ::testing::Test {
 protected:
  FailsafeStateMachine machine_{default_failsafe_policy(), kFailsafe, kCount};
};

TEST_F(RcFailsafeTest, StartsDisarmedOutputtingTheFailsafeChannels) {
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  EXPECT_EQ(out(machine_), vec(kFailsafe));
  machine_.update(5'000'000);
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
}

TEST_F(RcFailsafeTest, ArmedInputsWithoutAPriorDisarmAreRefused) {
  for (std::uint32_t t = 0; t < 1'000'000; t += kFrame) machine_.on_fresh_input(t, true, kFlying);
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  EXPECT_EQ(out(machine_), vec(kFailsafe));
  EXPECT_EQ(machine_.refused_arms(), 50U);
}

TEST_F(RcFailsafeTest, ArmsOnTheFifthConsecutiveArmedInputAfterADisarm) {
  machine_.on_fresh_input(0, false, kFailsafe);
  for (int i = 1; i <= 4; ++i) {
    machine_.on_fresh_input(static_cast<std::uint32_t>(i) * kFrame, true, kFlying);
    EXPECT_EQ(machine_.state(), LinkState::kDisarmed) << i;
    EXPECT_EQ(out(machine_), vec(kFailsafe));
  }
  machine_.on_fresh_input(5 * kFrame, true, kFlying);
  EXPECT_EQ(machine_.state(), LinkState::kArmed);
  EXPECT_EQ(out(machine_), vec(kFlying));
}

TEST_F(RcFailsafeTest, AGapInTheArmingSequenceRestartsTheCount) {
  machine_.on_fresh_input(0, false, kFailsafe);
  std::uint32_t t = 0;
  for (int i = 0; i < 4; ++i) machine_.on_fresh_input(t += kFrame, true, kFlying);
  t += 100000;  // a gap of the hold time breaks "consecutive"
  for (int i = 0; i < 4; ++i) {
    machine_.on_fresh_input(t += kFrame, true, kFlying);
    EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  }
  machine_.on_fresh_input(t += kFrame, true, kFlying);
  EXPECT_EQ(machine_.state(), LinkState::kArmed);
}

TEST_F(RcFailsafeTest, HoldsExactlyAt100msAndFailsafeExactlyAt300msWithoutInput) {
  const std::uint32_t last = arm(machine_, 1000);
  for (std::uint32_t dt = 0; dt <= 400000; dt += 1) {
    machine_.update(last + dt);
    const LinkState expected = dt < 100000   ? LinkState::kArmed
                               : dt < 300000 ? LinkState::kHold
                                             : LinkState::kFailsafe;
    ASSERT_EQ(machine_.state(), expected) << "dt " << dt << " us";
    if (expected == LinkState::kFailsafe) {
      ASSERT_EQ(out(machine_), vec(kFailsafe));
    } else {
      ASSERT_EQ(out(machine_), vec(kFlying)) << "hold keeps the last channels";
    }
  }
  EXPECT_EQ(machine_.failsafe_events(), 1U);
}

TEST_F(RcFailsafeTest, FreshInputDuringHoldResumesAtOnce) {
  const std::uint32_t last = arm(machine_, 0);
  machine_.update(last + 150000);
  ASSERT_EQ(machine_.state(), LinkState::kHold);
  machine_.on_fresh_input(last + 160000, true, kOther);
  EXPECT_EQ(machine_.state(), LinkState::kArmed);
  EXPECT_EQ(out(machine_), vec(kOther));
  EXPECT_EQ(machine_.failsafe_events(), 0U);
}

TEST_F(RcFailsafeTest, FreshArmedInputsDoNotLeaveFailsafe) {
  std::uint32_t t = arm(machine_, 0) + 300000;
  machine_.update(t);
  ASSERT_EQ(machine_.state(), LinkState::kFailsafe);
  for (int i = 0; i < 100; ++i) {
    machine_.on_fresh_input(t += kFrame, true, kFlying);
    machine_.update(t);
    ASSERT_EQ(machine_.state(), LinkState::kFailsafe);
    ASSERT_EQ(out(machine_), vec(kFailsafe));
  }
}

TEST_F(RcFailsafeTest, LeavesFailsafeOnlyAfterADisarmAndFiveConsecutiveArmedInputs) {
  std::uint32_t t = arm(machine_, 0) + 300000;
  machine_.update(t);
  ASSERT_EQ(machine_.state(), LinkState::kFailsafe);
  machine_.on_fresh_input(t += kFrame, false, kFailsafe);
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  for (int i = 0; i < 4; ++i) {
    machine_.on_fresh_input(t += kFrame, true, kFlying);
    EXPECT_EQ(out(machine_), vec(kFailsafe));
  }
  machine_.on_fresh_input(t += kFrame, true, kFlying);
  EXPECT_EQ(machine_.state(), LinkState::kArmed);
  EXPECT_EQ(out(machine_), vec(kFlying));
}

TEST_F(RcFailsafeTest, ADisarmedInputDisarmsImmediatelyFromEveryState) {
  std::uint32_t t = arm(machine_, 0);
  machine_.on_fresh_input(t += kFrame, false, kFailsafe);
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  t = arm(machine_, t);
  machine_.update(t += 150000);
  ASSERT_EQ(machine_.state(), LinkState::kHold);
  machine_.on_fresh_input(t += 1, false, kFailsafe);
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  EXPECT_EQ(out(machine_), vec(kFailsafe));
}

TEST_F(RcFailsafeTest, TimingsSurviveTheMicrosecondCounterWrapping) {
  const std::uint32_t start = 0xFFFFFFFFU - 150000U;  // arming ends 50 ms before the wrap
  const std::uint32_t last = arm(machine_, start);
  machine_.update(last + 99999U);
  EXPECT_EQ(machine_.state(), LinkState::kArmed);
  machine_.update(last + 100000U);
  EXPECT_EQ(machine_.state(), LinkState::kHold);
  machine_.update(last + 300000U);
  EXPECT_EQ(machine_.state(), LinkState::kFailsafe);
}

TEST_F(RcFailsafeTest, TripEntersFailsafeFromArmedButNotFromDisarmed) {
  machine_.trip();
  EXPECT_EQ(machine_.state(), LinkState::kDisarmed);
  arm(machine_, 0);
  machine_.trip();
  EXPECT_EQ(machine_.state(), LinkState::kFailsafe);
  EXPECT_EQ(machine_.failsafe_events(), 1U);
}

TEST(RcFailsafePolicy, RejectsInconsistentTimings) {
  auto p = default_failsafe_policy();
  EXPECT_TRUE(policy_valid(p));
  p.failsafe_after_us = p.hold_after_us;
  EXPECT_FALSE(policy_valid(p));
  p = default_failsafe_policy();
  p.arm_frames = 0;
  EXPECT_FALSE(policy_valid(p));
  p = default_failsafe_policy();
  p.hold_after_us = 0;
  EXPECT_FALSE(policy_valid(p));
}

}  // namespace
}  // namespace wingswarm::rc
