// VRPN stream parsing: cookie, descriptions, Pos_Quat reports, several messages per read and
// messages split across reads, and the handling of lying or wrong lengths.

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <random>
#include <vector>

#include "vrpn_protocol.hpp"

namespace wingswarm::mocap::vrpn {
namespace {

using Bytes = std::vector<std::uint8_t>;

void append(Bytes& a, const Bytes& b) { a.insert(a.end(), b.begin(), b.end()); }

Bytes cookie() {
  const auto c = make_cookie();
  return {c.begin(), c.end()};
}

Bytes pose_message(std::int32_t sender, std::int32_t type, std::uint32_t sec, std::uint32_t usec,
                   double x) {
  const auto payload = encode_pos_quat(0, {x, 2.0, 3.0}, {0.0, 0.0, 0.6, 0.8});
  return encode_message(sender, type, sec, usec, 9, payload);
}

// A server stream: cookie, descriptions of sender 3 "Plane1" and type 5 Pos_Quat, two poses.
Bytes typical_stream() {
  Bytes s = cookie();
  append(s, encode_description(kSenderDescription, 3, "Plane1"));
  append(s, encode_description(kTypeDescription, 5, kPosQuatTypeName));
  append(s, pose_message(3, 5, 100, 250000, 1.0));
  append(s, encode_description(kTypeDescription, 6, "vrpn_Tracker Velocity"));  // between reports
  append(s, encode_message(3, 6, 100, 260000, 10, Bytes(72, 0)));
  append(s, pose_message(3, 5, 100, 260000, 1.5));
  return s;
}

TEST(VrpnStream, AStreamWrittenByAnIndependentEncoderParses) {
  // fuzz/seeds/vrpn_stream.bin was written by a Python struct script from the documented layout
  // (big-endian header, padded payload); its first byte is the fuzz harness's mode byte.
  std::ifstream in(std::string(WINGSWARM_MOCAP_FUZZ_SEEDS) + "/vrpn_stream.bin", std::ios::binary);
  ASSERT_TRUE(in.good());
  const Bytes file{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  Bytes s = cookie();
  s.insert(s.end(), file.begin() + 1, file.end());
  StreamParser p;
  std::vector<TrackerPose> poses;
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kOk);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].sender, "Plane1");
  EXPECT_DOUBLE_EQ(poses[0].time, 100.005);
  EXPECT_EQ(poses[1].position, (std::array<double, 3>{1.5, 2.0, 3.0}));
  EXPECT_EQ(poses[1].quaternion, (std::array<double, 4>{0.0, 0.0, 0.0, 1.0}));
  EXPECT_EQ(p.pending_bytes(), 0u);
}

TEST(VrpnCookie, MatchesTheDocumentedText) {
  const auto c = make_cookie();
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(c.data()), 19), "vrpn: ver. 07.35  0");
  for (std::size_t i = 19; i < kCookieBytes; ++i) EXPECT_EQ(c[i], 0);
  EXPECT_TRUE(cookie_compatible(c));
  Bytes other(c.begin(), c.end());
  other[15] = '9';  // minor version differs: still compatible
  EXPECT_TRUE(cookie_compatible(other));
  other[12] = '8';  // major version differs
  EXPECT_FALSE(cookie_compatible(other));
}

TEST(VrpnMessage, IsPaddedToEightBytesWithTheUnpaddedLengthInItsHeader) {
  const Bytes payload(13, 0xAB);
  const auto m = encode_message(1, 2, 3, 4, 5, payload);
  EXPECT_EQ(m.size(), 24u + 16u);
  EXPECT_EQ(m[3], 24 + 13);  // big-endian u32 length
  EXPECT_EQ(m[11], 4);       // tv_usec
  EXPECT_EQ(m[23], 5);       // sequence in the header's padding
}

TEST(VrpnStream, WholeStreamInOneReadYieldsBothPoses) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  EXPECT_EQ(p.feed(typical_stream(), poses), StreamStatus::kOk);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].sender, "Plane1");
  EXPECT_EQ(poses[0].sensor, 0);
  EXPECT_DOUBLE_EQ(poses[0].time, 100.25);
  EXPECT_EQ(poses[0].position, (std::array<double, 3>{1.0, 2.0, 3.0}));
  EXPECT_EQ(poses[0].quaternion, (std::array<double, 4>{0.0, 0.0, 0.6, 0.8}));
  EXPECT_EQ(poses[1].position[0], 1.5);
  EXPECT_EQ(p.counters().descriptions, 3u);
  EXPECT_EQ(p.counters().other_messages, 1u);
  EXPECT_EQ(p.pending_bytes(), 0u);
}

TEST(VrpnStream, ByteAtATimeGivesTheSameResultAsOneRead) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  const auto s = typical_stream();
  for (std::uint8_t b : s) ASSERT_EQ(p.feed(std::span(&b, 1), poses), StreamStatus::kOk);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1].position[0], 1.5);
}

TEST(VrpnStream, RandomSplitsAcrossReadsGiveTheSameResult) {
  std::mt19937 rng(5);
  const auto s = typical_stream();
  for (int trial = 0; trial < 200; ++trial) {
    StreamParser p;
    std::vector<TrackerPose> poses;
    std::size_t at = 0;
    while (at < s.size()) {
      const std::size_t n = std::min<std::size_t>(s.size() - at, 1 + rng() % 60);
      ASSERT_EQ(p.feed(std::span(s).subspan(at, n), poses), StreamStatus::kOk);
      at += n;
    }
    ASSERT_EQ(poses.size(), 2u) << trial;
    EXPECT_EQ(poses[0].position[0], 1.0);
    EXPECT_EQ(poses[1].position[0], 1.5);
  }
}

TEST(VrpnStream, APoseWithAnyOtherPayloadLengthIsDroppedAndCounted) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s = cookie();
  append(s, encode_description(kSenderDescription, 0, "Plane1"));
  append(s, encode_description(kTypeDescription, 0, kPosQuatTypeName));
  append(s, encode_message(0, 0, 1, 0, 0, Bytes(56, 0)));
  append(s, encode_message(0, 0, 1, 0, 0, Bytes(72, 0)));
  append(s, pose_message(0, 0, 1, 0, 4.0));
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kOk);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].position[0], 4.0);
  EXPECT_EQ(p.counters().bad_pose_lengths, 2u);
}

TEST(VrpnStream, PosesBeforeTheirDescriptionsAreNotReported) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s = cookie();
  append(s, encode_description(kTypeDescription, 0, kPosQuatTypeName));
  append(s, pose_message(4, 0, 1, 0, 4.0));  // sender 4 not described yet
  append(s, pose_message(0, 1, 1, 0, 4.0));  // type 1 not described
  append(s, encode_description(kSenderDescription, 4, "Late"));
  append(s, pose_message(4, 0, 1, 0, 5.0));
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kOk);
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].sender, "Late");
  EXPECT_EQ(p.counters().unknown_senders, 1u);
  EXPECT_EQ(p.counters().other_messages, 1u);
}

TEST(VrpnStream, ADescriptionWhoseNameLengthLiesIsDroppedAndTheStreamGoesOn) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s = cookie();
  Bytes bad = encode_description(kSenderDescription, 0, "Plane1");
  bad[24 + 3] = 200;  // the name length claims more than the payload holds
  append(s, bad);
  append(s, encode_description(kTypeDescription, 0, kPosQuatTypeName));
  append(s, pose_message(0, 0, 1, 0, 4.0));
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kOk);
  EXPECT_TRUE(poses.empty());
  EXPECT_EQ(p.counters().bad_descriptions, 1u);
  EXPECT_EQ(p.counters().unknown_senders, 1u);
}

TEST(VrpnStream, AnImpossibleMessageLengthLosesFramingAndStopsTheParser) {
  for (std::uint32_t length : {0u, 23u, 70000u, 0xFFFFFFFFu}) {
    StreamParser p;
    std::vector<TrackerPose> poses;
    Bytes s = cookie();
    Bytes m = pose_message(0, 0, 1, 0, 4.0);
    for (int i = 0; i < 4; ++i) m[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (24 - 8 * i));
    append(s, m);
    EXPECT_EQ(p.feed(s, poses), StreamStatus::kBadLength) << length;
    EXPECT_EQ(p.pending_bytes(), 0u);
    EXPECT_EQ(p.feed(typical_stream(), poses), StreamStatus::kBadLength);  // stays failed
    EXPECT_TRUE(poses.empty());
  }
}

TEST(VrpnStream, ALongValidLengthWaitsForTheRestOfTheMessage) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s = cookie();
  append(s, encode_message(0, 9, 0, 0, 0, Bytes(60000, 1)));
  EXPECT_EQ(p.feed(std::span(s).first(5000), poses), StreamStatus::kOk);
  EXPECT_EQ(p.counters().messages, 0u);
  EXPECT_EQ(p.feed(std::span(s).subspan(5000), poses), StreamStatus::kOk);
  EXPECT_EQ(p.counters().messages, 1u);
  EXPECT_EQ(p.pending_bytes(), 0u);
}

TEST(VrpnStream, AForeignCookieIsRejected) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s(24, 'x');
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kBadCookie);
}

TEST(VrpnStream, DisconnectMessageEndsTheStream) {
  StreamParser p;
  std::vector<TrackerPose> poses;
  Bytes s = cookie();
  append(s, encode_message(0, kDisconnectMessage, 0, 0, 0, {}));
  EXPECT_EQ(p.feed(s, poses), StreamStatus::kDisconnected);
}

}  // namespace
}  // namespace wingswarm::mocap::vrpn
