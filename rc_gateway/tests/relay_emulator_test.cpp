// The compiled relay firmware (build_avr.sh's ppm_relay.elf, exactly what is flashed) in an
// emulated ATmega328P at 8 MHz (simavr): MSP frames and garbage put on its receive line at
// 250000 baud timing, its PPM pin timed to the cycle, its replies read off its transmitter.
// Timer1 ticks every microsecond from the cycle its clock starts, and each compare-output edge
// falls on a tick, so pulse widths below are whole microseconds, exact or wrong.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "emulated_relay.hpp"
#include "rc_shared/failsafe.hpp"
#include "rc_shared/msp.hpp"
#include "rc_shared/ppm_schedule.hpp"
#include "rc_shared/rc_frame.hpp"
#include "relay_config.h"
#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

using testing::EmulatedRelay;
using testing::RelayPin;
using Pulses = std::vector<std::uint16_t>;

constexpr double kByteUs = 40.0;  // one byte on a 250000 baud 8N1 line [us]
constexpr std::uint8_t kChannels = relay_config::kChannelCount;
constexpr std::uint8_t kArm = relay_config::kArmChannel;
// The empty MSP v2 reply to MSP_SET_RAW_RC (rc_gateway/README.md), CRC-8/DVB-S2 included.
const std::vector<std::uint8_t> kAck = {0x24, 0x58, 0x3e, 0x00, 0xc8, 0x00, 0x00, 0x00, 0xcb};

const Pulses kFailsafe(relay_config::kFailsafePulses, relay_config::kFailsafePulses + kChannels);
// The firmware's failsafe timings [us], and how late after them a change may show: the relay
// decodes the last frame up to ~2 ms after its end on the line, then acts within a pass.
constexpr auto kHoldUs = static_cast<double>(relay_config::kHoldAfterUs);
constexpr auto kFailsafeUs = static_cast<double>(relay_config::kFailsafeAfterUs);
constexpr double kLateUs = 3000;

std::uint16_t clamped(std::uint8_t channel, std::uint16_t us) {
  return std::clamp(us, relay_config::kSafeMin[channel], relay_config::kSafeMax[channel]);
}

Pulses clamped(const Pulses& p) {
  Pulses out(p.size());
  for (std::uint8_t i = 0; i < p.size(); ++i) out[i] = clamped(i, p[i]);
  return out;
}

Pulses with_arm(Pulses p, std::uint16_t arm) {
  p[kArm] = arm;
  return p;
}

// One PPM frame on OC1A: from the leading edge of its first separator to the next frame's.
struct PpmFrame {
  double start_us;                       // since reset
  std::vector<std::int64_t> slots;       // leading edge to leading edge [us], one per channel
  std::vector<std::int64_t> separators;  // [us], channels + 1
  std::int64_t period;                   // to the next frame's start [us]
};

// One reply: its bytes' write times into the transmitter.
struct Reply {
  double first_us;
  double max_gap_us;
};

// The ELF under test: the build's, or another (e.g. arduino-cli's) named by WINGSWARM_RELAY_ELF.
std::string relay_elf() {
  const char* other = std::getenv("WINGSWARM_RELAY_ELF");
  return other != nullptr && *other != '\0' ? other : WINGSWARM_PPM_RELAY_ELF;
}

class RelayFirmware : public ::testing::Test {
 protected:
  EmulatedRelay relay{relay_elf()};

  double send_frame(const Pulses& pulses, double at_us) {
    return relay.send(testing::rc_frame_bytes(pulses), at_us, kByteUs);
  }

  // A disarmed frame at t0, then relay_config::kArmFrames armed frames of `channels`, 20 ms
  // apart; returns when the last one ends on the line [us].
  double arm(double t0, const Pulses& channels) {
    double end = send_frame(with_arm(channels, kDisarmedPulse), t0);
    for (int i = 1; i <= relay_config::kArmFrames; ++i) {
      end = send_frame(with_arm(channels, kArmedPulse), t0 + 20000.0 * i);
    }
    return end;
  }

  // Timer1 tick [us since its start] of a cycle; edges come a few cycles after their tick.
  std::int64_t tick(std::uint64_t cycle) const {
    return static_cast<std::int64_t>((cycle - relay.timer1_start_cycle()) /
                                     EmulatedRelay::kCyclesPerUs);
  }
  double tick_to_us(std::int64_t t) const {
    return static_cast<double>(relay.timer1_start_cycle()) / EmulatedRelay::kCyclesPerUs +
           static_cast<double>(t);
  }

  // The complete frames on OC1A (a gap above the longest slot ends a frame). Fails the test on a
  // frame with another number of separators than channels + 1.
  std::vector<PpmFrame> ppm() const {
    const bool active = relay_config::kSeparatorHigh;
    std::vector<std::int64_t> lead, trail;
    for (const auto& e : relay.edges(RelayPin::kPpm)) {
      if (relay.timer1_start_cycle() == 0 || e.cycle < relay.timer1_start_cycle()) continue;
      if (e.level == active) {
        lead.push_back(tick(e.cycle));
      } else if (!lead.empty()) {
        trail.push_back(tick(e.cycle));
      }
    }
    std::vector<std::size_t> starts;  // indexes in lead of frame starts
    for (std::size_t i = 0; i < lead.size(); ++i) {
      if (i == 0 || lead[i] - lead[i - 1] > kPpmMaxSlotUs) starts.push_back(i);
    }
    std::vector<PpmFrame> frames;
    for (std::size_t f = 0; f + 1 < starts.size(); ++f) {
      PpmFrame fr;
      fr.start_us = tick_to_us(lead[starts[f]]);
      fr.period = lead[starts[f + 1]] - lead[starts[f]];
      for (std::size_t i = starts[f]; i < starts[f + 1]; ++i) {
        if (i + 1 < starts[f + 1]) fr.slots.push_back(lead[i + 1] - lead[i]);
        if (i < trail.size()) fr.separators.push_back(trail[i] - lead[i]);
      }
      EXPECT_EQ(fr.separators.size(), kChannels + 1U) << "frame at " << fr.start_us << " us";
      frames.push_back(fr);
    }
    return frames;
  }

  // The transmitted bytes as replies; fails the test on any byte that is not part of kAck.
  std::vector<Reply> replies() const {
    const auto& tx = relay.transmitted();
    EXPECT_EQ(tx.size() % kAck.size(), 0U) << "a reply cut short";
    std::vector<Reply> out;
    for (std::size_t r = 0; r + kAck.size() <= tx.size(); r += kAck.size()) {
      Reply rep{static_cast<double>(tx[r].cycle) / EmulatedRelay::kCyclesPerUs, 0.0};
      for (std::size_t i = 0; i < kAck.size(); ++i) {
        EXPECT_EQ(tx[r + i].value, kAck[i]) << "reply " << r / kAck.size() << " byte " << i;
        if (i > 0) {
          rep.max_gap_us =
              std::max(rep.max_gap_us, static_cast<double>(tx[r + i].cycle - tx[r + i - 1].cycle) /
                                           EmulatedRelay::kCyclesPerUs);
        }
      }
      out.push_back(rep);
    }
    return out;
  }

  // First time [us] the firmware's link state was `state` at or after `from_us` (0: never).
  double state_at(LinkState state, double from_us) const {
    for (const auto& c : relay.state_changes()) {
      const double t = static_cast<double>(c.cycle) / EmulatedRelay::kCyclesPerUs;
      if (t >= from_us && c.state == static_cast<std::uint8_t>(state)) return t;
    }
    return 0.0;
  }
  // The state in force at t_us.
  std::uint8_t state_during(double t_us) const {
    std::uint8_t s = 0;
    for (const auto& c : relay.state_changes()) {
      if (static_cast<double>(c.cycle) / EmulatedRelay::kCyclesPerUs > t_us) break;
      s = c.state;
    }
    return s;
  }
};

::testing::AssertionResult exact_frame(const PpmFrame& f, const Pulses& expected) {
  if (f.period != kPpmFrameUs) {
    return ::testing::AssertionFailure() << "period " << f.period << " us at " << f.start_us;
  }
  std::int64_t sum = 0;
  for (std::size_t i = 0; i < f.separators.size(); ++i) {
    if (f.separators[i] != kPpmSeparatorUs) {
      return ::testing::AssertionFailure()
             << "separator " << i << " is " << f.separators[i] << " us at " << f.start_us;
    }
  }
  if (f.slots.size() != expected.size()) {
    return ::testing::AssertionFailure() << f.slots.size() << " slots at " << f.start_us;
  }
  for (std::size_t i = 0; i < expected.size(); ++i) {
    sum += f.slots[i];
    if (f.slots[i] != expected[i]) {
      return ::testing::AssertionFailure()
             << "channel " << i << " is " << f.slots[i] << " us, commanded " << expected[i]
             << " us, frame at " << f.start_us << " us";
    }
  }
  if (kPpmFrameUs - sum - kPpmSeparatorUs < kPpmMinSyncUs) {
    return ::testing::AssertionFailure() << "sync gap too short at " << f.start_us;
  }
  return ::testing::AssertionSuccess();
}

Pulses slots_of(const PpmFrame& f) { return Pulses(f.slots.begin(), f.slots.end()); }

// A frame starting within this of a change may show either side of it: the channels reach the
// schedule a little before the reply that marks them leaves, and the state is sampled late [us].
constexpr double kRaceUs = 1000;

// Exact, with the pulses of `now`, or of `next` if that took effect within kRaceUs after it.
::testing::AssertionResult exact_frame_either(const PpmFrame& f, const Pulses& now,
                                              const Pulses& next, double next_at_us) {
  if (f.start_us > next_at_us - kRaceUs && f.start_us < next_at_us + kRaceUs &&
      slots_of(f) == next) {
    return exact_frame(f, next);
  }
  return exact_frame(f, now);
}

// Of frames applied at `applied_us` (ascending), the index of the last one applied before t_us.
std::size_t latest_before(const std::vector<double>& applied_us, double t_us) {
  std::size_t k = 0;
  while (k + 1 < applied_us.size() && applied_us[k + 1] < t_us) ++k;
  return k;
}

TEST_F(RelayFirmware, PowersUpWithFailsafePulsesInExactFramesOnBothOutputs) {
  // GIVEN the chip out of reset, no input WHEN it runs for half a second
  relay.run_until(500000);
  // THEN PPM frames of 22.5 ms carry the failsafe pulses to the microsecond
  ASSERT_NE(relay.timer1_start_cycle(), 0U) << "Timer1 never started";
  const auto frames = ppm();
  ASSERT_GE(frames.size(), 20U);
  EXPECT_NEAR(frames.front().start_us - tick_to_us(0), 1000.0, 100.0) << "first separator";
  for (const auto& f : frames) EXPECT_TRUE(exact_frame(f, kFailsafe));
  // ... the inverted copy on OC1B switches at the same ticks to the other level
  const auto& a = relay.edges(RelayPin::kPpm);
  const auto& b = relay.edges(RelayPin::kPpmInverted);
  std::vector<std::pair<std::int64_t, bool>> ta, tb;
  for (const auto& e : a) {
    if (e.cycle > relay.timer1_start_cycle() + 100 * 8) ta.emplace_back(tick(e.cycle), e.level);
  }
  for (const auto& e : b) {
    if (e.cycle > relay.timer1_start_cycle() + 100 * 8) tb.emplace_back(tick(e.cycle), !e.level);
  }
  EXPECT_EQ(ta, tb);
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.back().level, !a.back().level);
  // ... disarmed: LED off, no reply
  EXPECT_EQ(relay.diagnostics().link_state, static_cast<std::uint8_t>(LinkState::kDisarmed));
  ASSERT_FALSE(relay.edges(RelayPin::kLed).empty());
  EXPECT_FALSE(relay.edges(RelayPin::kLed).back().level);
  EXPECT_TRUE(relay.transmitted().empty());
}

TEST_F(RelayFirmware, ArmsOnTheFifthConsecutiveArmedFrameAfterADisarmedOne) {
  // GIVEN a disarmed frame, then armed frames 60 ms apart, each with other pulses
  std::vector<double> ends;
  ends.push_back(send_frame(with_arm(Pulses{1100, 1200, 1300, 1400, 0}, kDisarmedPulse), 10000));
  std::vector<Pulses> armed;
  for (int k = 1; k <= relay_config::kArmFrames + 1; ++k) {
    armed.push_back(with_arm(Pulses{static_cast<std::uint16_t>(1100 + 100 * k), 1250, 1750,
                                    static_cast<std::uint16_t>(1900 - 50 * k), 0},
                             kArmedPulse));
    ends.push_back(send_frame(armed.back(), 10000 + 60000.0 * k));
  }
  relay.run_until(ends.back() + 100000);
  // THEN one reply per frame, and PPM keeps the failsafe pulses until the fifth armed frame
  const auto rep = replies();
  ASSERT_EQ(rep.size(), ends.size());
  const double armed_at = rep[relay_config::kArmFrames].first_us;  // the fifth armed frame
  const Pulses fifth = clamped(armed[relay_config::kArmFrames - 1]);
  const Pulses sixth = clamped(armed.back());
  std::size_t shown = 0;
  for (const auto& f : ppm()) {
    if (f.start_us < armed_at) {
      EXPECT_TRUE(exact_frame_either(f, kFailsafe, fifth, armed_at));
    } else {
      EXPECT_TRUE(f.start_us < rep.back().first_us
                      ? exact_frame_either(f, fifth, sixth, rep.back().first_us)
                      : exact_frame(f, sixth));
      ++shown;
    }
  }
  EXPECT_GE(shown, 4U);
  // ... and the firmware's state went from disarmed to armed with that frame
  const double armed_state = state_at(LinkState::kArmed, 0);
  EXPECT_GT(armed_state, ends[relay_config::kArmFrames]);
  EXPECT_LT(armed_state, armed_at + 300);
  ASSERT_FALSE(relay.edges(RelayPin::kLed).empty());
  EXPECT_TRUE(relay.edges(RelayPin::kLed).back().level) << "LED on when armed";
}

TEST_F(RelayFirmware, ArmedFramesWithoutADisarmedOneFirstAreRefused) {
  // GIVEN ten armed frames at 50 Hz, and no disarmed one before them
  for (int k = 0; k < 10; ++k) {
    send_frame(with_arm(Pulses{1600, 1600, 1600, 1600, 0}, kArmedPulse), 10000 + 20000.0 * k);
  }
  relay.run_until(400000);
  // THEN the relay stays disarmed on its failsafe pulses
  EXPECT_EQ(replies().size(), 10U) << "refused frames are still acknowledged";
  for (const auto& f : ppm()) EXPECT_TRUE(exact_frame(f, kFailsafe));
  EXPECT_EQ(relay.diagnostics().link_state, static_cast<std::uint8_t>(LinkState::kDisarmed));
}

TEST_F(RelayFirmware, PulsesOutsideTheSafeRangeAreClampedAndOutsideTheWireRangeRefused) {
  // GIVEN an armed relay, then frames 40 ms apart with pulses at and beyond the limits
  double t = arm(10000, Pulses{1500, 1500, 1500, 1500, 0});
  const std::vector<Pulses> accepted = {{kWireMinPulse, 999, 1000, kWireMaxPulse, kArmedPulse},
                                        {2001, 2000, 1999, 1001, kArmedPulse},
                                        {1234, 801, 2199, 1500, kArmedPulse}};
  const std::vector<Pulses> refused = {{kWireMinPulse - 1, 1500, 1500, 1500, kArmedPulse},
                                       {1500, 1500, kWireMaxPulse + 1, 1500, kArmedPulse}};
  for (const auto& p : accepted) t = send_frame(p, t + 40000);
  for (const auto& p : refused) t = send_frame(p, t + 40000);
  relay.run_until(t + 60000);
  // THEN the accepted frames are replied to and played clamped, to the microsecond; the refused
  // ones get no reply and leave the last pulses playing
  const auto rep = replies();
  ASSERT_EQ(rep.size(), relay_config::kArmFrames + 1U + accepted.size());
  std::vector<double> applied;
  for (std::size_t k = 0; k < accepted.size(); ++k) {
    applied.push_back(rep[relay_config::kArmFrames + 1 + k].first_us);
  }
  std::vector<int> seen(accepted.size(), 0);
  for (const auto& f : ppm()) {
    if (f.start_us < applied.front() + kRaceUs) continue;
    const std::size_t k = latest_before(applied, f.start_us);
    if (k + 1 < accepted.size()) {
      EXPECT_TRUE(
          exact_frame_either(f, clamped(accepted[k]), clamped(accepted[k + 1]), applied[k + 1]));
    } else {
      EXPECT_TRUE(exact_frame(f, clamped(accepted[k])));
    }
    if (slots_of(f) == clamped(accepted[k])) ++seen[k];
  }
  for (std::size_t k = 0; k < accepted.size(); ++k) EXPECT_GE(seen[k], 1) << "frame " << k;
  EXPECT_EQ(clamped(accepted[0]), (Pulses{1000, 1000, 1000, 2000, 2000}));
}

TEST_F(RelayFirmware, HoldsAfter100msAndPlaysFailsafePulsesFrom300msAfterTheLastValidFrame) {
  // GIVEN an armed relay with 50 Hz frames, which then stop
  const Pulses flying = {1600, 1700, 1300, 1550, kArmedPulse};
  double last_end = arm(10000, flying);
  for (int i = 1; i <= 10; ++i) last_end = send_frame(flying, last_end + 20000 - 19 * kByteUs);
  relay.run_until(last_end + 1200000);
  const auto rep = replies();
  ASSERT_EQ(rep.size(), 16U);
  const double last_valid = last_end;  // its last byte on the line [us]
  // THEN the state goes to hold 100 ms and to failsafe 300 ms after it (within a pass or two)
  const double hold = state_at(LinkState::kHold, last_valid);
  const double failsafe = state_at(LinkState::kFailsafe, last_valid);
  ASSERT_GT(hold, 0.0);
  ASSERT_GT(failsafe, 0.0);
  EXPECT_GE(hold - last_valid, kHoldUs);
  EXPECT_LE(hold - last_valid, kHoldUs + kLateUs);
  EXPECT_GE(failsafe - last_valid, kFailsafeUs);
  EXPECT_LE(failsafe - last_valid, kFailsafeUs + kLateUs);
  // ... PPM plays the last pulses until failsafe, then the failsafe pulses from the next frame
  double first_failsafe = 0;
  for (const auto& f : ppm()) {
    if (f.start_us < rep.back().first_us + kRaceUs) continue;
    if (f.start_us < failsafe) {
      EXPECT_TRUE(exact_frame_either(f, clamped(flying), kFailsafe, failsafe));
      if (slots_of(f) == kFailsafe && first_failsafe == 0) first_failsafe = f.start_us;
    } else {
      EXPECT_TRUE(exact_frame(f, kFailsafe));
      if (first_failsafe == 0) first_failsafe = f.start_us;
    }
  }
  ASSERT_GT(first_failsafe, 0.0);
  EXPECT_GE(first_failsafe - last_valid, kFailsafeUs);
  EXPECT_LE(first_failsafe - failsafe, kPpmFrameUs + 100.0);
  // ... and the LED shows the state: on armed, bit 16 of the clock in hold (7.6 Hz), bit 19 in
  // failsafe (1 Hz); sampled every ms away from state changes and clock-bit flips
  const auto& led = relay.edges(RelayPin::kLed);
  auto led_at = [&](double t_us) {
    bool level = false;
    for (const auto& e : led) {
      if (static_cast<double>(e.cycle) / EmulatedRelay::kCyclesPerUs > t_us) break;
      level = e.level;
    }
    return level;
  };
  int checked = 0;
  for (double t = rep.back().first_us + 2000; t < last_valid + 1200000; t += 1000) {
    if (std::abs(t - hold) < 2000 || std::abs(t - failsafe) < 2000) continue;
    const auto clock = static_cast<std::uint32_t>(
        tick(static_cast<std::uint64_t>(t * EmulatedRelay::kCyclesPerUs)));
    if ((clock & 0xFFFFU) < 2000 || (clock & 0xFFFFU) > 0xFFFFU - 2000) continue;
    bool expect = true;
    if (state_during(t) == static_cast<std::uint8_t>(LinkState::kHold)) expect = (clock >> 16) & 1U;
    if (state_during(t) == static_cast<std::uint8_t>(LinkState::kFailsafe)) {
      expect = (clock >> 19) & 1U;
    }
    EXPECT_EQ(led_at(t), expect) << "LED at " << t << " us";
    ++checked;
  }
  EXPECT_GT(checked, 900);
  std::cout << "silence: hold " << (hold - last_valid) / 1000 << " ms, failsafe state "
            << (failsafe - last_valid) / 1000 << " ms, first failsafe PPM frame "
            << (first_failsafe - last_valid) / 1000 << " ms after the last valid frame's end ("
            << (hold - rep.back().first_us) / 1000 << ", "
            << (failsafe - rep.back().first_us) / 1000 << ", "
            << (first_failsafe - rep.back().first_us) / 1000 << " ms after its reply)\n";
}

TEST_F(RelayFirmware, CorruptedFramesAreIgnoredAndTheValidFramesBehindThemAccepted) {
  // GIVEN an armed relay; then every 60 ms one corrupted frame directly followed by a valid one
  double t = arm(10000, Pulses{1500, 1500, 1500, 1500, 0});
  const Pulses poison = {1234, 1234, 1234, 1234, kArmedPulse};  // must never be played
  std::vector<std::vector<std::uint8_t>> corrupt;
  auto frame = testing::rc_frame_bytes(poison);
  auto bad_crc = frame;
  bad_crc.back() ^= 0x01;
  corrupt.push_back(bad_crc);
  corrupt.emplace_back(frame.begin(), frame.begin() + 11);  // truncated
  auto flipped = frame;
  flipped[9] ^= 0x10;  // one payload bit
  corrupt.push_back(flipped);
  corrupt.push_back(testing::rc_frame_bytes(Pulses{1234, 1234, 1234, kArmedPulse}));  // 4 channels
  corrupt.push_back(testing::rc_frame_bytes(Pulses{1234, 1234, 1234, 1234, kArmedPulse, 1234}));
  std::vector<std::uint8_t> wrong_cmd(kMspMaxFrameSize);
  std::vector<std::uint8_t> payload;
  for (std::uint16_t p : poison) {
    payload.push_back(static_cast<std::uint8_t>(p & 0xFF));
    payload.push_back(static_cast<std::uint8_t>(p >> 8));
  }
  wrong_cmd.resize(msp_encode(MspDirection::kRequest, 0, kMspSetRawRc + 1, payload.data(),
                              static_cast<std::uint16_t>(payload.size()), wrong_cmd.data(),
                              wrong_cmd.size()));
  corrupt.push_back(wrong_cmd);
  std::vector<std::uint8_t> reply_dir(kMspMaxFrameSize);
  reply_dir.resize(msp_encode(MspDirection::kReply, 0, kMspSetRawRc, payload.data(),
                              static_cast<std::uint16_t>(payload.size()), reply_dir.data(),
                              reply_dir.size()));
  corrupt.push_back(reply_dir);
  std::vector<std::uint8_t> oversize = frame;  // size field 0x0c0a: far beyond the limit
  oversize[7] = 0x0c;
  corrupt.push_back(oversize);

  std::vector<Pulses> valid;
  for (std::size_t k = 0; k < corrupt.size(); ++k) {
    valid.push_back({static_cast<std::uint16_t>(1050 + 100 * k), 1900, 1100,
                     static_cast<std::uint16_t>(1950 - 100 * k), kArmedPulse});
    auto bytes = corrupt[k];
    const auto v = testing::rc_frame_bytes(valid.back());
    bytes.insert(bytes.end(), v.begin(), v.end());
    t = relay.send(bytes, t + 60000, kByteUs);
  }
  relay.run_until(t + 60000);
  // THEN exactly one reply per valid frame, each valid frame played, nothing of the poison
  const auto rep = replies();
  ASSERT_EQ(rep.size(), relay_config::kArmFrames + 1U + valid.size());
  std::vector<int> seen(valid.size(), 0);
  for (const auto& f : ppm()) {
    EXPECT_EQ(std::count(f.slots.begin(), f.slots.end(), 1234), 0) << "at " << f.start_us;
    const auto it = std::find(valid.begin(), valid.end(), slots_of(f));
    if (it != valid.end()) {
      EXPECT_TRUE(exact_frame(f, *it));
      ++seen[static_cast<std::size_t>(it - valid.begin())];
    }
  }
  for (std::size_t k = 0; k < valid.size(); ++k) EXPECT_GE(seen[k], 2) << "valid frame " << k;
  EXPECT_EQ(state_at(LinkState::kHold, 0), 0.0) << "a valid frame was lost";
}

TEST_F(RelayFirmware, ValidFramesAt50HzAreAllAppliedAndRepliedAtLineRate) {
  // GIVEN an armed relay WHEN 5 s of 50 Hz frames of random pulses (seeded) arrive
  std::mt19937 rng(11);
  double t = arm(10000, Pulses{1500, 1500, 1500, 1500, 0});
  std::vector<Pulses> sent;
  std::vector<double> ends;
  for (int i = 0; i < 250; ++i) {
    Pulses p = testing::random_pulses(rng, kChannels, kArm);
    p[kArm] = kArmedPulse;
    sent.push_back(p);
    ends.push_back(send_frame(p, t + 20000.0 * (i + 1) - 19 * kByteUs));
  }
  const auto wall0 = std::chrono::steady_clock::now();
  relay.run_until(ends.back() + 50000);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // THEN every frame is replied to once, within 3 ms of its end, its bytes at line rate: each
  // written within a byte time of the transmitter having room (simavr raises UDRE0 only when a
  // byte has left, the chip one byte earlier, so on the chip the line never idles in a reply)
  ASSERT_EQ(relay.uart_byte_us(), kByteUs);
  const auto rep = replies();
  ASSERT_EQ(rep.size(), relay_config::kArmFrames + 1U + sent.size());
  double worst_gap = 0, worst_latency = 0, mean_gap = 0;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const Reply& r = rep[relay_config::kArmFrames + 1 + i];
    EXPECT_GT(r.first_us, ends[i]);
    EXPECT_LT(r.first_us - ends[i], 3000.0) << "reply " << i;
    EXPECT_LT(r.max_gap_us, 2 * kByteUs) << "reply " << i << " not at line rate";
    worst_gap = std::max(worst_gap, r.max_gap_us);
    worst_latency = std::max(worst_latency, r.first_us - ends[i]);
  }
  const auto& tx = relay.transmitted();
  for (std::size_t r = 0; r + kAck.size() <= tx.size(); r += kAck.size()) {
    mean_gap += static_cast<double>(tx[r + kAck.size() - 1].cycle - tx[r].cycle) /
                EmulatedRelay::kCyclesPerUs / (kAck.size() - 1);
  }
  mean_gap /= static_cast<double>(tx.size() / kAck.size());
  // ... and every PPM frame plays, to the microsecond, the latest frame applied before it
  std::vector<double> applied;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    applied.push_back(rep[relay_config::kArmFrames + 1 + i].first_us);
  }
  std::size_t played = 0;
  for (const auto& f : ppm()) {
    if (f.start_us < applied.front() + kRaceUs || f.start_us > applied.back() - kRaceUs) continue;
    const std::size_t k = latest_before(applied, f.start_us);
    EXPECT_TRUE(exact_frame_either(f, clamped(sent[k]), clamped(sent[k + 1]), applied[k + 1]));
    ++played;
  }
  EXPECT_LT(mean_gap, kByteUs + 5.0);
  EXPECT_GT(played, 200U);
  EXPECT_EQ(state_at(LinkState::kHold, 0), 0.0);
  EXPECT_EQ(relay.diagnostics().rx_overflows, 0U);
  EXPECT_EQ(relay.diagnostics().rx_line_errors, 0U);
  EXPECT_EQ(relay.uart_overruns(), 0U);
  const double sim_s = relay.now_us() / 1e6;
  std::cout << "reply byte spacing: mean " << mean_gap << " us, worst " << worst_gap
            << " us (byte time " << relay.uart_byte_us() << " us); worst reply latency "
            << worst_latency << " us; " << sim_s << " s simulated, "
            << (ends.back() + 50000 - t) / 1e6 / wall_s << " simulated s per wall s\n";
  RecordProperty("simulated_s_per_wall_s",
                 std::to_string((ends.back() + 50000 - t) / 1e6 / wall_s));
}

// n bytes of garbage of one kind, seeded (test_streams.hpp); bad CRCs on random armed frames.
std::vector<std::uint8_t> garbage(const std::string& kind, std::size_t n, std::mt19937& rng) {
  return testing::garbage(kind, n, rng, [&rng] {
    return testing::rc_frame_bytes(testing::random_pulses(rng, kChannels, kArm));
  });
}

class LineRateGarbage : public RelayFirmware, public ::testing::WithParamInterface<const char*> {};

TEST_P(LineRateGarbage, HoldsAndFailsSafeOnTimeAndRearmsAfterwards) {
  // GIVEN an armed relay; then 600 ms of garbage back to back at line rate, right behind the last
  // valid frame; then a re-arming sequence and 50 Hz frames
  std::mt19937 rng(7);
  const Pulses flying = {1600, 1700, 1300, 1550, kArmedPulse};
  double last_valid = arm(10000, flying);
  for (int i = 1; i <= 5; ++i) last_valid = send_frame(flying, last_valid + 20000 - 19 * kByteUs);
  const double garbage_end = relay.send(
      garbage(GetParam(), static_cast<std::size_t>(600000 / kByteUs), rng), last_valid, kByteUs);
  const Pulses again = {1450, 1550, 1650, 1750, kArmedPulse};
  double t = arm(garbage_end + 20000, again);
  for (int i = 1; i <= 10; ++i) t = send_frame(again, t + 20000 - 19 * kByteUs);
  relay.run_until(t + 30000);
  // THEN hold 100 ms and failsafe 300 ms after the last valid frame, during the garbage
  const double hold = state_at(LinkState::kHold, last_valid);
  const double failsafe = state_at(LinkState::kFailsafe, last_valid);
  ASSERT_GT(hold, 0.0) << "never held";
  ASSERT_GT(failsafe, 0.0) << "never failed safe";
  EXPECT_GE(hold - last_valid, kHoldUs);
  EXPECT_LE(hold - last_valid, kHoldUs + kLateUs);
  EXPECT_GE(failsafe - last_valid, kFailsafeUs);
  EXPECT_LE(failsafe - last_valid, kFailsafeUs + kLateUs);
  EXPECT_LT(failsafe, garbage_end) << "failsafe came only after the stream stopped";
  // ... the PPM stays exact throughout, failsafe pulses from the first frame after failsafe
  const auto rep = replies();
  ASSERT_EQ(rep.size(), 2U * (relay_config::kArmFrames + 1U) + 15U) << "replies lost or extra";
  const double rearmed = rep[relay_config::kArmFrames + 1 + 5 + relay_config::kArmFrames].first_us;
  double first_failsafe = 0;
  for (const auto& f : ppm()) {
    if (f.start_us < rep[relay_config::kArmFrames + 1].first_us + kRaceUs) continue;
    if (f.start_us < failsafe) {
      EXPECT_TRUE(exact_frame_either(f, clamped(flying), kFailsafe, failsafe));
    } else if (f.start_us < rearmed) {
      EXPECT_TRUE(exact_frame_either(f, kFailsafe, clamped(again), rearmed));
    } else {
      EXPECT_TRUE(exact_frame(f, clamped(again)));
    }
    if (slots_of(f) == kFailsafe && first_failsafe == 0) first_failsafe = f.start_us;
  }
  ASSERT_GT(first_failsafe, 0.0);
  EXPECT_GE(first_failsafe - last_valid, kFailsafeUs);
  EXPECT_LE(first_failsafe - failsafe, kPpmFrameUs + 100.0);
  EXPECT_GT(relay.diagnostics().rx_overflows, 0U) << "the chip cannot decode at line rate";
  EXPECT_EQ(relay.uart_overruns(), 0U) << "input lost in the emulator, not in the firmware";
  EXPECT_EQ(relay.diagnostics().link_state, static_cast<std::uint8_t>(LinkState::kArmed));
  std::cout << GetParam() << ": hold " << (hold - last_valid) / 1000 << " ms, failsafe state "
            << (failsafe - last_valid) / 1000 << " ms, first failsafe PPM frame "
            << (first_failsafe - last_valid) / 1000 << " ms after the last valid frame's end; "
            << relay.diagnostics().rx_overflows << " bytes dropped by the full receive ring\n";
}

INSTANTIATE_TEST_SUITE_P(Kinds, LineRateGarbage,
                         ::testing::Values("random", "bad_crc", "text", "dollars"));

}  // namespace
}  // namespace wingswarm::rc
