// The relay firmware's logic (exactly what runs on the Pro Mini): acknowledgements, clamping,
// rejection of bad frames, and its own failsafe timings on an injected clock.

#include "rc_shared/ppm_relay.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

constexpr std::uint32_t kFrame = 20000;  // gateway frame period [us]

RelaySettings settings() { return testing::relay_settings(1450); }

std::vector<std::uint16_t> channels(const PpmRelay& r) {
  return {r.channels(), r.channels() + r.count()};
}

void send(PpmRelay& relay, const std::vector<std::uint16_t>& pulses, std::uint32_t t) {
  for (auto b : testing::rc_frame_bytes(pulses)) relay.receive(b, t);
}

std::vector<std::uint8_t> drain(PpmRelay& relay) {
  std::vector<std::uint8_t> out;
  std::uint8_t b;
  while (relay.take_tx_byte(&b)) out.push_back(b);
  return out;
}

// Disarmed frame, then five armed ones at 50 Hz; returns the time of the last.
std::uint32_t arm(PpmRelay& relay, const std::vector<std::uint16_t>& flying, std::uint32_t t) {
  auto disarmed = flying;
  disarmed[4] = kDisarmedPulse;
  send(relay, disarmed, t);
  for (int i = 0; i < 5; ++i) send(relay, flying, t += kFrame);
  return t;
}

const std::vector<std::uint16_t> kFlying = {1600, 1700, 1300, 1550, kArmedPulse};

TEST(RcPpmRelay, SettingsOfTheSketchAreValidAndBadOnesAreNot) {
  EXPECT_TRUE(relay_settings_valid(settings()));
  auto s = settings();
  s.failsafe_pulses[4] = kArmedPulse;  // failsafe must never arm
  EXPECT_FALSE(relay_settings_valid(s));
  s = settings();
  s.failsafe_pulses[0] = 900;  // outside its safe range
  EXPECT_FALSE(relay_settings_valid(s));
  s = settings();
  s.rules.arm_channel = 5;
  EXPECT_FALSE(relay_settings_valid(s));
}

TEST(RcPpmRelay, AcknowledgesEachValidFrameWithOneEmptyReply) {
  PpmRelay relay(settings());
  std::uint8_t ack[kMspOverhead];
  encode_set_raw_rc_ack(ack, sizeof(ack));
  const std::vector<std::uint8_t> one(ack, ack + kMspOverhead);
  send(relay, kFlying, 0);
  EXPECT_EQ(drain(relay), one);
  send(relay, kFlying, kFrame);
  send(relay, kFlying, 2 * kFrame);
  auto two = one;
  two.insert(two.end(), one.begin(), one.end());
  EXPECT_EQ(drain(relay), two);
  EXPECT_EQ(relay.stats().acks_sent, 3U);
}

TEST(RcPpmRelay, BadFramesGetNoAcknowledgementAndChangeNothing) {
  PpmRelay relay(settings());
  const auto t = arm(relay, kFlying, 0);
  drain(relay);
  send(relay, {1600, 1700, 2300, 1550, kArmedPulse}, t + 1);  // pulse off the wire range
  send(relay, {1600, 1700, 1300, 1550, 1500}, t + 2);         // arm ambiguous
  send(relay, {1600, 1700, 1300, 1550}, t + 3);               // wrong channel count
  EXPECT_TRUE(drain(relay).empty());
  EXPECT_EQ(channels(relay), kFlying);
  EXPECT_EQ(relay.decoder_stats().rejected + relay.decoder_stats().oversize, 3U);
}

TEST(RcPpmRelay, PulsesOutsideTheSafeRangeAreClamped) {
  PpmRelay relay(settings());
  arm(relay, {900, 2100, 1500, 1500, kArmedPulse}, 0);
  EXPECT_EQ(channels(relay), (std::vector<std::uint16_t>{1000, 2000, 1500, 1500, kArmedPulse}));
  EXPECT_GT(relay.stats().clamped, 0U);
}

TEST(RcPpmRelay, HoldsAfter100msAndFailsafeAfter300msOnItsOwn) {
  PpmRelay relay(settings());
  const std::uint32_t last = arm(relay, kFlying, 0);
  ASSERT_EQ(relay.state(), LinkState::kArmed);
  // The sketch calls update() on every loop pass: step 100 us, far finer than a frame.
  std::uint32_t hold_at = 0;
  std::uint32_t failsafe_at = 0;
  for (std::uint32_t dt = 0; dt <= 500000; dt += 100) {
    relay.update(last + dt);
    if (hold_at == 0 && relay.state() == LinkState::kHold) hold_at = dt;
    if (failsafe_at == 0 && relay.state() == LinkState::kFailsafe) failsafe_at = dt;
    ASSERT_EQ(relay.count(), 5) << "PPM never stops: always a full set of channels";
    for (auto c : channels(relay)) ASSERT_TRUE(c >= 1000 && c <= 2000);
  }
  EXPECT_EQ(hold_at, 100000U);
  EXPECT_EQ(failsafe_at, 300000U);
  EXPECT_EQ(channels(relay), (std::vector<std::uint16_t>{1000, 1500, 1450, 1500, kDisarmedPulse}));
}

TEST(RcPpmRelay, RecoversFromFailsafeOnlyAfterTheArmChannelGoesLowThenHigh) {
  PpmRelay relay(settings());
  std::uint32_t t = arm(relay, kFlying, 0) + 400000;
  relay.update(t);
  ASSERT_EQ(relay.state(), LinkState::kFailsafe);
  for (int i = 0; i < 50; ++i) send(relay, kFlying, t += kFrame);  // link back, still armed
  EXPECT_EQ(relay.state(), LinkState::kFailsafe);
  t = arm(relay, kFlying, t + kFrame);
  EXPECT_EQ(relay.state(), LinkState::kArmed);
  EXPECT_EQ(channels(relay), kFlying);
}

TEST(RcPpmRelay, FullTransmitQueueDropsAcknowledgementsAndCountsThem) {
  PpmRelay relay(settings());
  for (int i = 0; i < 10; ++i) send(relay, kFlying, static_cast<std::uint32_t>(i) * kFrame);
  EXPECT_EQ(relay.stats().acks_sent, 4U);
  EXPECT_EQ(relay.stats().acks_dropped, 6U);
  EXPECT_EQ(drain(relay).size(), 4 * kMspOverhead);
}

TEST(RcPpmRelay, GarbageNeverMovesTheOutputs) {
  std::mt19937 rng(77);
  PpmRelay relay(settings());
  const std::uint32_t t = arm(relay, kFlying, 0);
  for (int i = 0; i < 100000; ++i) {
    relay.receive(static_cast<std::uint8_t>(rng()),
                  t + static_cast<std::uint32_t>(i) / 100);  // 1 ms of bytes
    ASSERT_TRUE(relay.state() == LinkState::kArmed || relay.state() == LinkState::kHold);
    ASSERT_EQ(channels(relay), kFlying);
  }
  EXPECT_EQ(relay.stats().frames_applied, 6U);
}

}  // namespace
}  // namespace wingswarm::rc
