// The relay's receive path (the shared decoder with the relay's size limit and frame filter)
// against corrupted streams, all seeded: random garbage, exhaustive single-bit flips, truncated
// frames, wrong length fields. Properties: no frame that was not sent intact is ever accepted,
// and the decoder is back in step by the next intact frame.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "rc_shared/msp.hpp"
#include "rc_shared/rc_frame.hpp"
#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

using testing::random_pulses;
using testing::rc_frame_bytes;
using testing::uniform;
using Pulses = std::vector<std::uint16_t>;

constexpr RcFrameRules kRules{5, 4};

bool relay_filter(const MspFrame& frame, void* /*context*/) {
  RcFrame parsed;
  return parse_set_raw_rc(frame, kRules, &parsed) == RcFrameError::kNone;
}

// The decoder exactly as PpmRelay configures it.
MspDecoder relay_decoder() { return MspDecoder(2 * kRules.channel_count, &relay_filter, nullptr); }

std::vector<Pulses> decode(MspDecoder& decoder, const std::vector<std::uint8_t>& bytes) {
  std::vector<Pulses> out;
  MspFrame f;
  for (auto b : bytes) {
    decoder.push(b);
    while (decoder.poll(&f)) out.push_back(testing::pulses_of(f));
  }
  return out;
}

void append(std::vector<std::uint8_t>& stream, const std::vector<std::uint8_t>& bytes) {
  stream.insert(stream.end(), bytes.begin(), bytes.end());
}

TEST(RcMspCorruption, RandomGarbageBetweenFramesHidesNoFrameAndInventsNone) {
  std::mt19937 rng(20240601);
  std::vector<std::uint8_t> stream;
  std::vector<Pulses> sent;
  for (int i = 0; i < 3000; ++i) {
    const auto n = uniform(rng, 0, 60);
    for (std::uint32_t k = 0; k < n; ++k) {
      // Garbage rich in frame starts, so that candidates really begin inside it.
      const auto r = uniform(rng, 0, 9);
      stream.push_back(r == 0   ? '$'
                       : r == 1 ? 'X'
                       : r == 2 ? '<'
                                : static_cast<std::uint8_t>(rng()));
    }
    sent.push_back(random_pulses(rng, kRules.channel_count, kRules.arm_channel));
    append(stream, rc_frame_bytes(sent.back()));
  }
  auto decoder = relay_decoder();
  const auto got = decode(decoder, stream);
  EXPECT_EQ(got, sent);
  EXPECT_GT(decoder.stats().garbage_bytes, 10000U);
}

TEST(RcMspCorruption, PureRandomBytesNeverYieldAFrame) {
  std::mt19937 rng(7);
  std::vector<std::uint8_t> stream(1 << 20);
  for (auto& b : stream) b = static_cast<std::uint8_t>(rng());
  auto decoder = relay_decoder();
  EXPECT_TRUE(decode(decoder, stream).empty());
  MspDecoder unfiltered;  // even without the relay's filter and with the largest size limit
  EXPECT_TRUE(decode(unfiltered, stream).empty());
}

TEST(RcMspCorruption, EverySingleBitFlipIsRejectedAndTheNextFrameDecodes) {
  std::mt19937 rng(99);
  const Pulses before = random_pulses(rng, kRules.channel_count, kRules.arm_channel);
  const Pulses after = {1111, 1222, 1333, 1444, kArmedPulse};
  for (int trial = 0; trial < 20; ++trial) {
    const Pulses victim = random_pulses(rng, kRules.channel_count, kRules.arm_channel);
    const auto clean = rc_frame_bytes(victim);
    for (std::size_t bit = 0; bit < 8 * clean.size(); ++bit) {
      auto broken = clean;
      broken[bit / 8] = static_cast<std::uint8_t>(broken[bit / 8] ^ (1U << (bit % 8)));
      std::vector<std::uint8_t> stream;
      append(stream, rc_frame_bytes(before));
      append(stream, broken);
      append(stream, rc_frame_bytes(after));
      auto decoder = relay_decoder();
      const auto got = decode(decoder, stream);
      ASSERT_EQ(got, (std::vector<Pulses>{before, after})) << "trial " << trial << " bit " << bit;
    }
  }
}

TEST(RcMspCorruption, TruncatedFramesAreDroppedAndFollowingFramesDecode) {
  std::mt19937 rng(4242);
  std::vector<std::uint8_t> stream;
  std::vector<Pulses> sent;
  std::vector<Pulses> truncated;
  for (int i = 0; i < 4000; ++i) {
    const auto p = random_pulses(rng, kRules.channel_count, kRules.arm_channel);
    auto bytes = rc_frame_bytes(p);
    if (uniform(rng, 0, 2) == 0) {
      bytes.resize(uniform(rng, 1, static_cast<std::uint32_t>(bytes.size() - 1)));
      truncated.push_back(p);
    } else {
      sent.push_back(p);
    }
    append(stream, bytes);
  }
  auto decoder = relay_decoder();
  const auto got = decode(decoder, stream);
  // Nothing invented: every accepted frame was sent. A truncated frame whose missing CRC byte
  // happens to equal the next frame's '$' (1 in 256) is its own, genuine content.
  std::size_t genuine_truncated = 0;
  for (const auto& g : got) {
    const bool intact = std::find(sent.begin(), sent.end(), g) != sent.end();
    const bool own = std::find(truncated.begin(), truncated.end(), g) != truncated.end();
    EXPECT_TRUE(intact || own);
    genuine_truncated += (!intact && own) ? 1U : 0U;
  }
  // In step again by the next intact frame: each such CRC coincidence costs at most the frame
  // whose '$' it took, nothing else is lost.
  std::size_t recovered = 0;
  for (const auto& s : sent) recovered += std::count(got.begin(), got.end(), s) > 0 ? 1U : 0U;
  EXPECT_GE(recovered + genuine_truncated, sent.size());
  EXPECT_LE(genuine_truncated, truncated.size() / 100 + 1);
  EXPECT_GE(decoder.stats().crc_errors + decoder.stats().bad_headers + decoder.stats().rejected,
            truncated.size() / 2);
}

TEST(RcMspCorruption, WrongLengthFieldsAreRejectedEvenWithAValidCrc) {
  std::mt19937 rng(5);
  for (std::uint16_t size = 0; size <= kMspMaxPayload; ++size) {
    if (size == 2 * kRules.channel_count) continue;
    // A well-formed, CRC-valid MSP_SET_RAW_RC with the wrong channel count ...
    std::vector<std::uint8_t> payload(size);
    for (std::size_t i = 0; i + 1 < payload.size(); i += 2) {
      payload[i] = 0xdc;
      payload[i + 1] = 0x05;  // 1500 us
    }
    std::vector<std::uint8_t> wrong(kMspMaxFrameSize);
    wrong.resize(msp_encode(MspDirection::kRequest, 0, kMspSetRawRc, payload.data(), size,
                            wrong.data(), wrong.size()));
    // ... and a correct frame whose length field alone was changed (CRC not fixed up).
    auto relabelled = rc_frame_bytes(random_pulses(rng, kRules.channel_count, kRules.arm_channel));
    relabelled[6] = static_cast<std::uint8_t>(size);
    const Pulses next = random_pulses(rng, kRules.channel_count, kRules.arm_channel);
    std::vector<std::uint8_t> stream;
    append(stream, wrong);
    append(stream, relabelled);
    append(stream, rc_frame_bytes(next));
    auto decoder = relay_decoder();
    EXPECT_EQ(decode(decoder, stream), (std::vector<Pulses>{next})) << "size " << size;
  }
}

TEST(RcMspCorruption, ByteSplitsAcrossReadsDoNotMatter) {
  // The decoder sees the same result whether bytes arrive one by one or after long pauses:
  // push order is all that counts (the UART ISR hands bytes over in arbitrary batches).
  std::mt19937 rng(3);
  std::vector<std::uint8_t> stream;
  std::vector<Pulses> sent;
  for (int i = 0; i < 200; ++i) {
    sent.push_back(random_pulses(rng, kRules.channel_count, kRules.arm_channel));
    append(stream, rc_frame_bytes(sent.back()));
  }
  auto decoder = relay_decoder();
  std::vector<Pulses> got;
  MspFrame f;
  std::size_t i = 0;
  while (i < stream.size()) {
    const auto batch = std::min<std::size_t>(uniform(rng, 1, 40), stream.size() - i);
    for (std::size_t k = 0; k < batch; ++k) decoder.push(stream[i + k]);
    i += batch;
    while (decoder.poll(&f)) got.push_back(testing::pulses_of(f));
  }
  EXPECT_EQ(got, sent);
}

}  // namespace
}  // namespace wingswarm::rc
