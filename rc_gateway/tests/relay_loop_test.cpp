// The relay firmware's main loop (rc_shared/relay_loop.hpp, exactly what the chip runs) against a
// simulated UART and clock in which time advances with the work done: each byte decoded costs
// what it costs the 8 MHz chip, and bytes arrive at line rate (250000 baud: 40 us a byte) into a
// 64-byte receive ring that drops what does not fit. Line-rate garbage must give hold at 100 ms
// and failsafe at 300 ms after the last valid frame; 50 Hz valid frames must lose nothing.

#include "rc_shared/relay_loop.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <deque>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

constexpr std::uint32_t kByteOnWire = 40;     // [us] at 250000 baud, 8N1
constexpr std::uint32_t kDecodeCost = 95;     // [us] per byte, the worst measured on the chip
constexpr std::uint32_t kPassCost = 30;       // [us] of the loop's own work per pass
constexpr std::uint32_t kClockReadCost = 2;   // [us]

RelaySettings settings() { return testing::relay_settings(1450); }

// The chip as the loop sees it: its clock, its receive ring, its transmitter.
struct SimulatedChip {
  std::uint32_t now = 0;                                   // [us]
  std::deque<std::pair<std::uint32_t, std::uint8_t>> line;  // bytes and their arrival times
  std::deque<std::uint8_t> ring;                            // the 64-slot ring holds 63
  std::uint64_t overflows = 0;
  std::uint32_t tx_free_at = 0;                             // the transmitter is busy until
  std::vector<std::uint32_t> tx_times;                      // when each reply byte left [us]

  void arrive() {
    while (!line.empty() && line.front().first <= now) {
      if (ring.size() < 63) {
        ring.push_back(line.front().second);
      } else {
        ++overflows;
      }
      line.pop_front();
    }
  }
  // The port of relay_pass.
  std::uint32_t micros() {
    now += kClockReadCost;
    arrive();
    return now;
  }
  bool rx_pop(std::uint8_t* byte) {
    arrive();
    if (ring.empty()) return false;
    *byte = ring.front();
    ring.pop_front();
    now += kDecodeCost;  // the decode that follows
    return true;
  }
  bool tx_push(std::uint8_t) {
    // Sent by the data-register-empty interrupt: one byte per byte time, back to back.
    tx_free_at = std::max(tx_free_at, now) + kByteOnWire;
    tx_times.push_back(tx_free_at);
    return true;
  }
  void set_channels(const std::uint16_t*, std::uint8_t) {}

  // Bytes put on the line back to back from time t; returns when the last has arrived.
  std::uint32_t send(const std::vector<std::uint8_t>& bytes, std::uint32_t t) {
    for (std::uint8_t b : bytes) line.emplace_back(t += kByteOnWire, b);
    return t;
  }
};

const std::vector<std::uint16_t> kFlying = {1600, 1700, 1300, 1550, kArmedPulse};

// Arms the relay with 50 Hz frames (a disarmed one, then ten armed); returns when the last
// armed frame's last byte arrives.
std::uint32_t arm_frames(SimulatedChip* chip) {
  auto disarmed = kFlying;
  disarmed[4] = kDisarmedPulse;
  std::uint32_t t = chip->send(testing::rc_frame_bytes(disarmed), 1000);
  for (int i = 0; i < 10; ++i) t = chip->send(testing::rc_frame_bytes(kFlying), 1000 + 20000 * (i + 1));
  return t;
}

struct Timeline {
  std::uint32_t last_valid = 0;  // when the relay applied its last valid frame [us]
  std::uint32_t hold = 0, failsafe = 0;
  bool armed_once = false;
};

// Runs the loop (the product's, or the one before the fix) until `end`.
template <class Pass>
Timeline fly(SimulatedChip* chip, PpmRelay* relay, std::uint32_t end, Pass pass) {
  Timeline tl;
  std::uint32_t applied = 0;
  while (chip->now < end) {
    pass();
    chip->now += kPassCost;
    if (relay->stats().frames_applied != applied) {
      applied = relay->stats().frames_applied;
      tl.last_valid = chip->now;
      tl.hold = tl.failsafe = 0;
    }
    if (relay->state() == LinkState::kArmed) tl.armed_once = true;
    if (tl.hold == 0 && relay->state() == LinkState::kHold) tl.hold = chip->now;
    if (tl.failsafe == 0 && relay->state() == LinkState::kFailsafe) tl.failsafe = chip->now;
  }
  return tl;
}

// n bytes of garbage of one kind (test_streams.hpp); bad CRCs on the flying frame.
std::vector<std::uint8_t> garbage(const std::string& kind, std::size_t n, std::mt19937& rng) {
  return testing::garbage(kind, n, rng, [] { return testing::rc_frame_bytes(kFlying); });
}

// Armed by 50 Hz frames, then 600 ms of garbage of one kind back to back at line rate: when the
// last armed frame and the garbage end arrive [us].
struct GarbageStream {
  std::uint32_t armed_end = 0, garbage_end = 0;
};
GarbageStream armed_then_garbage(SimulatedChip* chip, const char* kind) {
  std::mt19937 rng(7);
  GarbageStream g;
  g.armed_end = arm_frames(chip);
  g.garbage_end = chip->send(garbage(kind, 600000 / kByteOnWire, rng), g.armed_end + 5000);
  return g;
}

class LineRateGarbage : public ::testing::TestWithParam<const char*> {};

TEST_P(LineRateGarbage, HoldsAt100msAndFailsSafeAt300msAfterTheLastValidFrame) {
  // GIVEN an armed relay, then 600 ms of garbage back to back at line rate
  SimulatedChip chip;
  PpmRelay relay(settings());
  const auto [armed_end, garbage_end] = armed_then_garbage(&chip, GetParam());
  // WHEN the loop runs through it
  const Timeline tl = fly(&chip, &relay, garbage_end + 50000,
                          [&] { relay_pass(relay, chip, true); });
  // THEN the failsafe's clock ran: hold and failsafe on time, within one pass
  ASSERT_TRUE(tl.armed_once);
  ASSERT_GT(tl.last_valid, 0u);
  EXPECT_LT(tl.last_valid, armed_end + 2000) << "a garbage byte counted as a frame";
  ASSERT_GT(tl.hold, 0u) << "never held";
  ASSERT_GT(tl.failsafe, 0u) << "never failed safe";
  const std::uint32_t pass_max = kPassCost + kMaxBytesPerPass * kDecodeCost + 4 * kClockReadCost;
  EXPECT_GE(tl.hold - tl.last_valid, 100000u - pass_max);
  EXPECT_LE(tl.hold - tl.last_valid, 100000u + pass_max);
  EXPECT_GE(tl.failsafe - tl.last_valid, 300000u - pass_max);
  EXPECT_LE(tl.failsafe - tl.last_valid, 300000u + pass_max);
  EXPECT_LT(tl.failsafe, garbage_end) << "failsafe came only after the stream stopped";
  EXPECT_GT(chip.overflows, 0u) << "the chip cannot decode at line rate: the ring overflows";
}

INSTANTIATE_TEST_SUITE_P(Kinds, LineRateGarbage,
                         ::testing::Values("random", "bad_crc", "text", "dollars"));

// The loop before the fix (drain the ring, then let time pass once): the same stream keeps it
// armed to the end, which is what the test above would catch.
TEST(RelayLoop, TheLoopThatDrainedEverythingFirstStayedArmedUnderGarbage) {
  SimulatedChip chip;
  PpmRelay relay(settings());
  const std::uint32_t garbage_end = armed_then_garbage(&chip, "random").garbage_end;
  const Timeline tl = fly(&chip, &relay, garbage_end, [&] {
    const std::uint32_t now = chip.micros();
    std::uint8_t b;
    while (chip.rx_pop(&b)) relay.receive(b, now);
    relay.update(now);
  });
  EXPECT_TRUE(tl.armed_once);
  EXPECT_EQ(tl.failsafe, 0u) << "the old loop failed safe: the simulation misses the defect";
}

TEST(RelayLoop, ValidFramesAt50HzAreAllAppliedAndEveryReplyLeavesAtLineRate) {
  SimulatedChip chip;
  PpmRelay relay(settings());
  std::mt19937 rng(3);
  const int frames = 100;  // 2 s
  std::uint32_t t = 0;
  for (int i = 0; i < frames; ++i) {
    t = chip.send(testing::rc_frame_bytes(testing::random_pulses(rng, 5, 4)), 1000 + 20000 * i);
  }
  fly(&chip, &relay, t + 20000, [&] { relay_pass(relay, chip, true); });
  EXPECT_EQ(chip.overflows, 0u);
  EXPECT_EQ(relay.stats().frames_applied, static_cast<std::uint32_t>(frames));
  EXPECT_EQ(relay.stats().acks_sent, static_cast<std::uint32_t>(frames));
  EXPECT_EQ(relay.stats().acks_dropped, 0u);
  EXPECT_EQ(relay.tx_pending(), 0u);
  const std::size_t reply = chip.tx_times.size() / frames;
  ASSERT_EQ(chip.tx_times.size(), reply * frames);
  ASSERT_GT(reply, 1u);
  for (std::size_t r = 0; r < static_cast<std::size_t>(frames); ++r) {
    for (std::size_t i = 1; i < reply; ++i) {
      EXPECT_EQ(chip.tx_times[r * reply + i] - chip.tx_times[r * reply + i - 1], kByteOnWire)
          << "reply " << r << " byte " << i << " not back to back";
    }
  }
}

TEST(RelayLoop, InvalidSettingsDropEveryByteAndKeepTheFailsafeChannels) {
  SimulatedChip chip;
  PpmRelay relay(settings());
  const std::uint32_t end = arm_frames(&chip);
  fly(&chip, &relay, end + 20000, [&] { relay_pass(relay, chip, false); });
  EXPECT_EQ(relay.stats().frames_applied, 0u);
  EXPECT_EQ(relay.state(), LinkState::kDisarmed);
  EXPECT_EQ(std::vector<std::uint16_t>(relay.channels(), relay.channels() + relay.count()),
            (std::vector<std::uint16_t>{1000, 1500, 1450, 1500, kDisarmedPulse}));
  EXPECT_TRUE(chip.line.empty() && chip.ring.empty()) << "the bytes were drained all the same";
}

}  // namespace
}  // namespace wingswarm::rc
