// MSP v2 framing: CRC-8/DVB-S2, the worked example of protocols.md byte for byte, encoder
// limits, and the decoder on clean input.

#include "rc_shared/msp.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "rc_shared/crc8_dvb_s2.hpp"
#include "rc_shared/rc_frame.hpp"
#include "test_streams.hpp"

namespace wingswarm::rc {
namespace {

std::vector<MspFrame> decode_all(MspDecoder& decoder, const std::vector<std::uint8_t>& bytes) {
  std::vector<MspFrame> frames;
  MspFrame f;
  for (auto b : bytes) {
    decoder.push(b);
    while (decoder.poll(&f)) frames.push_back(f);
  }
  return frames;
}

TEST(RcCrc8DvbS2, CheckValueOf123456789Is0xBC) {
  const char* text = "123456789";
  EXPECT_EQ(crc8_dvb_s2(reinterpret_cast<const std::uint8_t*>(text), std::strlen(text)), 0xBC);
}

TEST(RcCrc8DvbS2, ByteWiseUpdateMatchesTheBufferFunction) {
  const std::uint8_t data[] = {0x00, 0xC8, 0x00, 0x08, 0x00, 0xDC, 0x05};
  std::uint8_t crc = 0;
  for (auto b : data) crc = crc8_dvb_s2_update(crc, b);
  EXPECT_EQ(crc, crc8_dvb_s2(data, sizeof(data)));
  EXPECT_EQ(crc8_dvb_s2(nullptr, 0), 0);
}

TEST(RcMspEncode, FourChannelExampleMatchesTheReferenceBytes) {
  // protocols.md: 4 channels at 1500, 1500, 1000, 1500.
  const std::vector<std::uint8_t> expected = {0x24, 0x58, 0x3c, 0x00, 0xc8, 0x00, 0x08, 0x00, 0xdc,
                                              0x05, 0xdc, 0x05, 0xe8, 0x03, 0xdc, 0x05, 0x98};
  const std::uint16_t pulses[] = {1500, 1500, 1000, 1500};
  std::uint8_t out[kMspMaxFrameSize];
  const std::size_t n = encode_set_raw_rc(pulses, 4, out, sizeof(out));
  ASSERT_EQ(n, expected.size());
  EXPECT_EQ(std::vector<std::uint8_t>(out, out + n), expected);
}

TEST(RcMspEncode, AcknowledgementIsAnEmptyReplyWithItsCrc) {
  std::uint8_t out[kMspOverhead];
  ASSERT_EQ(encode_set_raw_rc_ack(out, sizeof(out)), kMspOverhead);
  const std::uint8_t body[] = {0x00, 0xc8, 0x00, 0x00, 0x00};
  const std::vector<std::uint8_t> expected = {
      0x24, 0x58, 0x3e, 0x00, 0xc8, 0x00, 0x00, 0x00, crc8_dvb_s2(body, sizeof(body))};
  EXPECT_EQ(std::vector<std::uint8_t>(out, out + kMspOverhead), expected);
}

TEST(RcMspEncode, RefusesOversizePayloadsAndShortBuffers) {
  std::uint8_t payload[kMspMaxPayload + 1] = {};
  std::uint8_t out[kMspMaxFrameSize + 1];
  EXPECT_EQ(msp_encode(MspDirection::kRequest, 0, 1, payload, kMspMaxPayload + 1, out, sizeof(out)),
            0U);
  EXPECT_EQ(msp_encode(MspDirection::kRequest, 0, 1, payload, 4, out, 12), 0U);
  EXPECT_EQ(msp_encode(MspDirection::kRequest, 0, 1, payload, 4, out, 13), 13U);
  EXPECT_EQ(msp_encode(MspDirection::kRequest, 0, 1, nullptr, 4, out, sizeof(out)), 0U);
  const std::uint16_t nine[9] = {1500, 1500, 1500, 1500, 1500, 1500, 1500, 1500, 1500};
  EXPECT_EQ(encode_set_raw_rc(nine, 9, out, sizeof(out)), 0U);
  EXPECT_EQ(encode_set_raw_rc(nine, 0, out, sizeof(out)), 0U);
}

TEST(RcMspDecoder, DecodesTheReferenceExample) {
  MspDecoder decoder;
  const auto frames = decode_all(decoder, {0x24, 0x58, 0x3c, 0x00, 0xc8, 0x00, 0x08, 0x00, 0xdc,
                                           0x05, 0xdc, 0x05, 0xe8, 0x03, 0xdc, 0x05, 0x98});
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].direction, MspDirection::kRequest);
  EXPECT_EQ(frames[0].command, kMspSetRawRc);
  EXPECT_EQ(testing::pulses_of(frames[0]), (std::vector<std::uint16_t>{1500, 1500, 1000, 1500}));
  EXPECT_EQ(decoder.buffered(), 0U);
  EXPECT_EQ(decoder.stats().frames, 1U);
}

TEST(RcMspDecoder, RoundTripsEveryPayloadSizeUpToTheLimit) {
  std::mt19937 rng(11);
  MspDecoder decoder;
  for (std::uint16_t size = 0; size <= kMspMaxPayload; ++size) {
    std::vector<std::uint8_t> payload(size);
    for (auto& b : payload) b = static_cast<std::uint8_t>(rng());
    std::vector<std::uint8_t> bytes(kMspMaxFrameSize);
    bytes.resize(msp_encode(MspDirection::kReply, 0x5A, static_cast<std::uint16_t>(0x1234 + size),
                            payload.data(), size, bytes.data(), bytes.size()));
    const auto frames = decode_all(decoder, bytes);
    ASSERT_EQ(frames.size(), 1U) << "size " << size;
    EXPECT_EQ(frames[0].flag, 0x5A);
    EXPECT_EQ(frames[0].command, 0x1234 + size);
    ASSERT_EQ(frames[0].size, size);
    EXPECT_EQ(std::vector<std::uint8_t>(frames[0].payload, frames[0].payload + size), payload);
  }
}

TEST(RcMspDecoder, SizeAboveTheLimitIsDroppedAtTheHeaderAndTheNextFrameDecodes) {
  MspDecoder decoder(10);
  auto big = testing::rc_frame_bytes({1500, 1500, 1500, 1500, 1500, 1500});  // 12-byte payload
  const auto good = testing::rc_frame_bytes({1100, 1200, 1300, 1400, 1000});
  big.resize(kMspHeaderSize);  // the decoder must not wait for the announced payload
  big.insert(big.end(), good.begin(), good.end());
  const auto frames = decode_all(decoder, big);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(testing::pulses_of(frames[0]),
            (std::vector<std::uint16_t>{1100, 1200, 1300, 1400, 1000}));
  EXPECT_EQ(decoder.stats().oversize, 1U);
}

TEST(RcMspDecoder, FilterRejectionRescansTheRejectedBytes) {
  // A CRC-valid reply that the filter refuses hides nothing; the request after it is found.
  MspDecoder decoder(kMspMaxPayload, [](const MspFrame& f, void*) {
    return f.direction == MspDirection::kRequest;
  });
  std::vector<std::uint8_t> bytes(kMspOverhead);
  encode_set_raw_rc_ack(bytes.data(), bytes.size());
  const auto good = testing::rc_frame_bytes({1500, 1500, 1000, 1500});
  bytes.insert(bytes.end(), good.begin(), good.end());
  const auto frames = decode_all(decoder, bytes);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].direction, MspDirection::kRequest);
  EXPECT_EQ(decoder.stats().rejected, 1U);
}

TEST(RcMspDecoder, FrameHiddenInsideABrokenFrameIsRecovered) {
  // A header announcing 40 bytes swallows a complete frame; its CRC fails, and the rescan of the
  // buffered bytes finds the frame inside.
  std::vector<std::uint8_t> bytes = {'$', 'X', '<', 0, 0xc8, 0, 40, 0};
  const auto good = testing::rc_frame_bytes({1234, 1500, 1000, 1500});
  bytes.insert(bytes.end(), good.begin(), good.end());
  bytes.resize(bytes.size() + 40 - good.size() + 1, 0x11);  // rest of the bogus payload and CRC
  MspDecoder decoder;
  const auto frames = decode_all(decoder, bytes);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(testing::pulses_of(frames[0]), (std::vector<std::uint16_t>{1234, 1500, 1000, 1500}));
  EXPECT_GE(decoder.stats().crc_errors, 1U);
}

TEST(RcMspDecoder, PushOnAFullUnpolledBufferDropsTheOldestByteAndCountsIt) {
  MspDecoder decoder;
  for (std::size_t i = 0; i < kMspMaxFrameSize + 5; ++i) decoder.push(0x00);
  EXPECT_EQ(decoder.buffered(), kMspMaxFrameSize);
  EXPECT_EQ(decoder.stats().overflows, 5U);
  MspFrame f;
  EXPECT_FALSE(decoder.poll(&f));
  EXPECT_EQ(decoder.buffered(), 0U);
}

TEST(RcFrame, ParseChecksDirectionCommandSizeRangeAndArm) {
  const RcFrameRules rules{5, 4};
  MspFrame f{};
  RcFrame out{};
  auto make = [&](const std::vector<std::uint16_t>& p) {
    const auto bytes = testing::rc_frame_bytes(p);
    MspDecoder d;
    for (auto b : bytes) d.push(b);
    EXPECT_TRUE(d.poll(&f));
  };
  make({1500, 1500, 1500, 1500, 2000});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kNone);
  EXPECT_TRUE(out.armed);
  EXPECT_EQ(out.count, 5);
  make({1500, 1500, 1500, 1500, 1000});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kNone);
  EXPECT_FALSE(out.armed);
  make({1500, 1500, 1500, 1500, 1500});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kArmAmbiguous);
  make({1500, 1500, 2201, 1500, 1000});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kPulseOutOfRange);
  make({1500, 799, 1500, 1500, 1000});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kPulseOutOfRange);
  make({1500, 1500, 1500, 1000});
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kWrongSize);
  make({1500, 1500, 1500, 1500, 1000});
  f.command = 201;
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kWrongCommand);
  f.command = kMspSetRawRc;
  f.direction = MspDirection::kReply;
  EXPECT_EQ(parse_set_raw_rc(f, rules, &out), RcFrameError::kNotARequest);
  EXPECT_FALSE(rules_valid(RcFrameRules{5, 5}));
  EXPECT_FALSE(rules_valid(RcFrameRules{9, 0}));
  EXPECT_FALSE(rules_valid(RcFrameRules{0, 0}));
}

}  // namespace
}  // namespace wingswarm::rc
