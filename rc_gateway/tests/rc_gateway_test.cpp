// The gateway's control cycle on an injected clock: calibrated frames for known commands,
// failsafe timings within one frame period, re-arm, dropped commands, acknowledgements and
// link health.

#include "wingswarm/rc/rc_gateway.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>

#include "rc_shared/rc_frame.hpp"
#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

constexpr std::uint64_t kPeriod = 20000;  // 50 Hz [us]

GatewaySettings settings() {
  GatewaySettings s;
  s.agent_id = 3;
  s.calibration = default_calibration();  // T A E R arm; 1000-2000 us over +-0.5 rad
  return s;
}

core::ActuatorCommand cmd(double stamp, bool armed = true, double aileron = 0.25) {
  core::ActuatorCommand c;
  c.agent_id = 3;
  c.stamp = stamp;
  c.throttle = 0.5;
  c.aileron = aileron;
  c.elevator = -0.1;
  c.rudder = 0.0;
  c.armed = armed;
  c.mode = core::CommandMode::kTracking;
  return c;
}

// Decodes a frame with the relay's own rules.
std::vector<std::uint16_t> decode(const OutgoingFrame& f) {
  MspDecoder d(10);
  for (std::size_t i = 0; i < f.size; ++i) d.push(f.bytes[i]);
  MspFrame m;
  EXPECT_TRUE(d.poll(&m));
  RcFrame rc;
  EXPECT_EQ(parse_set_raw_rc(m, RcFrameRules{5, 4}, &rc), RcFrameError::kNone);
  return {rc.channels, rc.channels + rc.count};
}

void ack(RcGateway& g, std::uint64_t now) {
  std::uint8_t a[kMspOverhead];
  encode_set_raw_rc_ack(a, sizeof(a));
  g.on_serial_bytes(a, sizeof(a), now);
}

// Disarmed command, then armed ones each frame, acknowledged, until armed; returns the time.
std::uint64_t arm(RcGateway& g, std::uint64_t t, double& stamp) {
  g.on_command(cmd(stamp += 0.02, false), t);
  for (int i = 0; i < 20 && g.state() != LinkState::kArmed; ++i) {
    t += kPeriod;
    g.on_command(cmd(stamp += 0.02), t);
    g.tick(t);
    ack(g, t + 1000);
  }
  return t;
}

const std::vector<std::uint16_t> kExpected = {1500, 1750, 1400, 1500, kArmedPulse};
const std::vector<std::uint16_t> kFailsafe = {1000, 1500, 1500, 1500, kDisarmedPulse};

TEST(RcGateway, KnownCommandsBecomeCrcValidFramesWithTheCalibratedPulses) {
  RcGateway g(settings());
  double stamp = 0.0;
  std::uint64_t t = arm(g, 1000000, stamp);
  ASSERT_EQ(g.state(), LinkState::kArmed);
  for (int i = 0; i < 10; ++i) {
    t += kPeriod;
    g.on_command(cmd(stamp += 0.02), t);
    const auto f = g.tick(t);
    EXPECT_EQ(f.state, LinkState::kArmed);
    EXPECT_EQ(decode(f), kExpected);
  }
}

TEST(RcGateway, StartsDisarmedSendingFailsafeChannels) {
  RcGateway g(settings());
  const auto f = g.tick(0);
  EXPECT_EQ(f.state, LinkState::kDisarmed);
  EXPECT_EQ(decode(f), kFailsafe);
}

TEST(RcGateway, HoldWithin100msAndFailsafeWithin300msPlusOneFramePeriod) {
  // Commands stop at an arbitrary phase relative to the frame clock; over many phases the first
  // hold frame and the first failsafe frame come no later than one period after the deadline.
  for (std::uint64_t phase = 0; phase < kPeriod; phase += 1370) {
    RcGateway g(settings());
    double stamp = 0.0;
    std::uint64_t t = arm(g, 5000000, stamp);
    const std::uint64_t last_command = t + phase;
    g.on_command(cmd(stamp += 0.02), last_command);
    std::uint64_t first_hold = 0;
    std::uint64_t first_failsafe = 0;
    for (t += kPeriod; t < last_command + 1000000; t += kPeriod) {
      const auto f = g.tick(t);
      ack(g, t + 1000);
      const auto since = t - last_command;
      if (f.state == LinkState::kHold && first_hold == 0) first_hold = since;
      if (f.state == LinkState::kFailsafe && first_failsafe == 0) first_failsafe = since;
      if (since < 100000) {
        ASSERT_EQ(f.state, LinkState::kArmed) << since;
      }
      if (f.state == LinkState::kHold) {
        ASSERT_EQ(decode(f), kExpected) << "hold repeats the last channels";
      }
      if (f.state == LinkState::kFailsafe) {
        ASSERT_EQ(decode(f), kFailsafe);
      }
    }
    EXPECT_GE(first_hold, 100000U);
    EXPECT_LT(first_hold, 100000U + kPeriod);
    EXPECT_GE(first_failsafe, 300000U);
    EXPECT_LT(first_failsafe, 300000U + kPeriod);
    EXPECT_EQ(g.health(t).state, LinkState::kFailsafe);
  }
}

TEST(RcGateway, FailsafeEndsOnlyAfterTheAgentDisarmsAndRearms) {
  RcGateway g(settings());
  double stamp = 0.0;
  std::uint64_t t = arm(g, 0, stamp) + 400000;
  g.tick(t);
  ASSERT_EQ(g.state(), LinkState::kFailsafe);
  for (int i = 0; i < 50; ++i) {
    t += kPeriod;
    g.on_command(cmd(stamp += 0.02), t);  // commands are back, still armed
    ASSERT_EQ(decode(g.tick(t)), kFailsafe);
    ack(g, t + 1000);
  }
  t = arm(g, t, stamp);
  EXPECT_EQ(g.state(), LinkState::kArmed);
  t += kPeriod;
  g.on_command(cmd(stamp += 0.02), t);
  EXPECT_EQ(decode(g.tick(t)), kExpected);
}

TEST(RcGateway, PassiveModeIsNeverForwarded) {
  RcGateway g(settings());
  double stamp = 0.0;
  std::uint64_t t = arm(g, 0, stamp);
  auto passive = cmd(stamp += 0.02);
  passive.mode = core::CommandMode::kPassive;
  g.on_command(passive, t += kPeriod);
  EXPECT_EQ(g.state(), LinkState::kDisarmed);
  EXPECT_EQ(decode(g.tick(t)), kFailsafe);
}

TEST(RcGateway, OtherAgentsStaleAndMalformedCommandsAreDroppedAndCounted) {
  RcGateway g(settings());
  double stamp = 10.0;
  std::uint64_t t = arm(g, 0, stamp);
  auto other = cmd(stamp + 1.0, true, -0.5);
  other.agent_id = 4;
  EXPECT_EQ(g.on_command(other, t), CommandResult::kWrongAgent);
  EXPECT_EQ(g.on_command(cmd(stamp), t), CommandResult::kDuplicate);
  EXPECT_EQ(g.on_command(cmd(stamp - 0.5), t), CommandResult::kDuplicate);
  auto nan = cmd(stamp + 1.0);
  nan.elevator = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g.on_command(nan, t), CommandResult::kInvalid);
  auto over = cmd(stamp + 1.0);
  over.throttle = 1.5;
  EXPECT_EQ(g.on_command(over, t), CommandResult::kInvalid);
  EXPECT_EQ(decode(g.tick(t)), kExpected);
  const auto& c = g.counters();
  EXPECT_EQ(c.commands_wrong_agent, 1U);
  EXPECT_EQ(c.commands_duplicate, 2U);
  EXPECT_EQ(c.commands_invalid, 2U);
  // Dropped commands are not fresh: the link still goes to hold on time.
  for (int i = 0; i < 6; ++i) {
    t += kPeriod;
    g.on_command(other, t);
    g.on_command(cmd(stamp), t);
    g.tick(t);
    ack(g, t + 1000);
  }
  EXPECT_EQ(g.state(), LinkState::kHold);
}

TEST(RcGateway, CommandsTooFarFromTheWallClockAreRejectedWhenConfigured) {
  auto s = settings();
  s.max_command_age_s = 0.05;
  RcGateway g(s);
  EXPECT_EQ(g.on_command(cmd(100.0, false), 0, 100.2), CommandResult::kTooOld);
  EXPECT_EQ(g.on_command(cmd(100.0, false), 0, 100.01), CommandResult::kAccepted);
}

TEST(RcGateway, AcknowledgementsGiveRoundTripTimeAndAge) {
  RcGateway g(settings());
  g.tick(1000000);
  EXPECT_LT(g.health(1000000).round_trip_time_s, 0.0);
  ack(g, 1003500);
  auto h = g.health(1010000);
  EXPECT_EQ(h.frames_sent, 1U);
  EXPECT_EQ(h.frames_acknowledged, 1U);
  EXPECT_NEAR(h.round_trip_time_s, 0.0035, 1e-9);
  EXPECT_NEAR(h.last_ack_age_s, 0.0065, 1e-9);
  EXPECT_EQ(h.agent_id, 3U);
  EXPECT_EQ(std::vector<std::uint16_t>(h.channels.begin(), h.channels.begin() + 5), kFailsafe);
}

TEST(RcGateway, LostAcknowledgementsDoNotSkewLaterRoundTrips) {
  RcGateway g(settings());
  g.tick(0);  // never acknowledged
  g.tick(20000);
  g.tick(200000);
  ack(g, 202000);  // the first two are older than the 100 ms timeout: lost
  EXPECT_NEAR(g.health(202000).round_trip_time_s, 0.002, 1e-9);
  EXPECT_EQ(g.monitor().frames_lost(), 2U);
  ack(g, 203000);  // nothing waiting
  EXPECT_EQ(g.monitor().unmatched_acks(), 1U);
}

TEST(RcGateway, SerialGarbageAndUnexpectedFramesAreCountedNotTakenAsAcks) {
  RcGateway g(settings());
  g.tick(0);
  std::mt19937 rng(12);
  std::vector<std::uint8_t> garbage(5000);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng() % 0x24);  // never a '$'
  g.on_serial_bytes(garbage.data(), garbage.size(), 1000);
  const auto request = testing::rc_frame_bytes({1500, 1500, 1500, 1500, 1000});  // an echo
  g.on_serial_bytes(request.data(), request.size(), 1000);
  std::uint8_t err[kMspOverhead];
  msp_encode(MspDirection::kError, 0, kMspSetRawRc, nullptr, 0, err, sizeof(err));
  g.on_serial_bytes(err, sizeof(err), 1000);
  EXPECT_EQ(g.health(1000).frames_acknowledged, 0U);
  EXPECT_EQ(g.decoder_stats().garbage_bytes, 5000U);
  EXPECT_EQ(g.counters().unexpected_frames, 1U);
  EXPECT_EQ(g.counters().error_replies, 1U);
}

TEST(RcGateway, SilentRelayTripsTheGatewayIntoFailsafeLikeTheRelayItself) {
  RcGateway g(settings());
  double stamp = 0.0;
  std::uint64_t t = arm(g, 0, stamp);
  ASSERT_EQ(g.state(), LinkState::kArmed);
  const std::uint64_t last_ack = t + 1000;
  std::uint64_t tripped_after = 0;
  for (int i = 0; i < 30 && tripped_after == 0; ++i) {
    t += kPeriod;
    g.on_command(cmd(stamp += 0.02), t);  // commands keep coming, acknowledgements do not
    if (g.tick(t).state == LinkState::kFailsafe) tripped_after = t - last_ack;
  }
  EXPECT_GE(tripped_after, 300000U);
  EXPECT_LT(tripped_after, 300000U + kPeriod);
  EXPECT_EQ(g.counters().ack_loss_trips, 1U);

  auto s = settings();
  s.ack_loss_failsafe = false;
  RcGateway lenient(s);
  stamp = 0.0;
  t = arm(lenient, 0, stamp);
  for (int i = 0; i < 30; ++i) {
    t += kPeriod;
    lenient.on_command(cmd(stamp += 0.02), t);
    ASSERT_EQ(lenient.tick(t).state, LinkState::kArmed);
  }
}

}  // namespace
}  // namespace wingswarm::rc
