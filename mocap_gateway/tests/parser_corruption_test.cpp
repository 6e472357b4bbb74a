// Seeded randomized truncation and corruption of NatNet and VRPN input: the parsers never crash,
// never read past the buffer (the sanitizer build checks that), and reject what is broken.

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

#include "natnet_encoder.hpp"
#include "natnet_protocol.hpp"
#include "vrpn_protocol.hpp"

namespace wingswarm::mocap {
namespace {

using Bytes = std::vector<std::uint8_t>;
constexpr std::uint64_t kSeed = 20261212;
constexpr int kTrials = 20000;

const natnet::Version kVersions[] = {{3, 0, 0, 0}, {3, 1, 0, 0}, {4, 0, 0, 0}, {4, 1, 0, 0}, {4, 2, 0, 0}};

Bytes random_frame(std::mt19937_64& rng, const natnet::Version& v) {
  std::uniform_int_distribution<int> small(0, 3);
  natnet::FrameContent c;
  c.frame_number = static_cast<std::int32_t>(rng());
  for (int i = small(rng); i > 0; --i) {
    natnet::RigidBodyPose b;
    b.id = small(rng);
    b.position = {1.0F, 2.0F, 3.0F};
    b.quaternion = {0.0F, 0.0F, 0.0F, 1.0F};
    b.params = static_cast<std::int16_t>(small(rng));
    c.rigid_bodies.push_back(b);
  }
  c.marker_sets = small(rng);
  c.unlabeled_markers = small(rng);
  c.skeletons = small(rng);
  c.assets = small(rng);
  c.labeled_markers = small(rng);
  c.force_plates = small(rng);
  c.devices = small(rng);
  return natnet::encode_frame(c, v);
}

// One random mutation: flip a byte, overwrite an aligned i32 with an extreme, cut, or extend.
void mutate(std::mt19937_64& rng, Bytes& b) {
  if (b.empty()) return;
  std::uniform_int_distribution<std::size_t> at(0, b.size() - 1);
  switch (rng() % 4) {
    case 0:
      b[at(rng)] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
      break;
    case 1: {
      const std::size_t i = at(rng) & ~std::size_t{3};
      const std::int32_t extremes[] = {-1, 0x7FFFFFFF, 0x40000000, 100001, 65536, 1};
      const std::int32_t x = extremes[rng() % 6];
      for (std::size_t k = 0; k < 4 && i + k < b.size(); ++k) b[i + k] = static_cast<std::uint8_t>(x >> (8 * k));
      break;
    }
    case 2:
      b.resize(at(rng));
      break;
    default:
      b.insert(b.end(), rng() % 16, static_cast<std::uint8_t>(rng()));
      break;
  }
}

TEST(ParserCorruption, TruncatedNatNetFramesAreAlwaysRejected) {
  std::mt19937_64 rng(kSeed);
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto& v = kVersions[rng() % 5];
    const Bytes frame = random_frame(rng, v);
    const std::size_t cut = rng() % frame.size();  // strictly shorter
    natnet::Packet packet;
    ASSERT_NE(natnet::split_packet(std::span(frame).first(cut), packet), natnet::ParseError::kNone);
    if (cut < natnet::kHeaderBytes) continue;
    natnet::FrameOfData f;
    ASSERT_NE(natnet::parse_frame_of_data(std::span(frame).subspan(4, cut - 4), v, f),
              natnet::ParseError::kNone)
        << "trial " << trial << " cut " << cut;
  }
}

TEST(ParserCorruption, CorruptedNatNetPacketsNeverCrashAndRarelyParse) {
  std::mt19937_64 rng(kSeed + 1);
  int accepted = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto& v = kVersions[rng() % 5];
    Bytes b = rng() % 2 == 0 ? random_frame(rng, v)
                             : natnet::encode_model_definitions({{"A", 1, -1, {}}, {"B", 2, 0, {}}}, v);
    for (int m = 1 + static_cast<int>(rng() % 3); m > 0; --m) mutate(rng, b);
    natnet::Packet packet;
    if (natnet::split_packet(b, packet) != natnet::ParseError::kNone) {
      // Parse the raw payload anyway: the parsers must also survive a lying header.
      packet.payload = std::span(b).subspan(std::min<std::size_t>(4, b.size()));
    }
    for (const auto& version : kVersions) {
      natnet::FrameOfData f;
      natnet::ModelDefinitions d;
      natnet::ServerInfo s;
      const bool ok = natnet::parse_frame_of_data(packet.payload, version, f) == natnet::ParseError::kNone;
      natnet::parse_model_definitions(packet.payload, version, d);
      natnet::parse_server_info(packet.payload, s);
      if (ok) {
        ++accepted;
        // Whatever parsed must be internally consistent with the bytes it came from.
        ASSERT_LE(f.rigid_bodies.size() * natnet::kRigidBodyBytes, packet.payload.size());
      }
    }
  }
  // Most mutations break a packet; a flipped bit in a float payload legitimately does not.
  EXPECT_LT(accepted, kTrials * 5);
}

vrpn::TrackerPose parse_whole(const Bytes& s, std::size_t& count, vrpn::StreamStatus& status) {
  vrpn::StreamParser p;
  std::vector<vrpn::TrackerPose> poses;
  status = p.feed(s, poses);
  count = poses.size();
  return poses.empty() ? vrpn::TrackerPose{} : poses.back();
}

Bytes random_vrpn_stream(std::mt19937_64& rng) {
  const auto cookie = vrpn::make_cookie();
  Bytes s(cookie.begin(), cookie.end());
  const auto add = [&s](const Bytes& m) { s.insert(s.end(), m.begin(), m.end()); };
  add(vrpn::encode_description(vrpn::kSenderDescription, 0, "Plane1"));
  add(vrpn::encode_description(vrpn::kTypeDescription, 2, vrpn::kPosQuatTypeName));
  for (int i = static_cast<int>(rng() % 6); i > 0; --i) {
    if (rng() % 3 == 0) add(vrpn::encode_description(vrpn::kSenderDescription, i, "Body" + std::to_string(i)));
    const auto payload = vrpn::encode_pos_quat(0, {1.0 * i, 2.0, 3.0}, {0, 0, 0, 1});
    add(vrpn::encode_message(static_cast<std::int32_t>(rng() % 3), 2, 1, 2, 3, payload));
  }
  return s;
}

TEST(ParserCorruption, VrpnStreamsGiveTheSameResultForAnySplitAndSurviveCorruption) {
  std::mt19937_64 rng(kSeed + 2);
  for (int trial = 0; trial < kTrials / 4; ++trial) {
    Bytes s = random_vrpn_stream(rng);
    if (trial % 2 == 1) {
      for (int m = 1 + static_cast<int>(rng() % 3); m > 0; --m) mutate(rng, s);
    }
    std::size_t whole_count = 0;
    vrpn::StreamStatus whole_status{};
    const auto whole_last = parse_whole(s, whole_count, whole_status);
    // The same bytes in random chunks.
    vrpn::StreamParser p;
    std::vector<vrpn::TrackerPose> poses;
    std::size_t at = 0;
    vrpn::StreamStatus status = vrpn::StreamStatus::kOk;
    while (at < s.size()) {
      const std::size_t n = std::min<std::size_t>(s.size() - at, 1 + rng() % 100);
      status = p.feed(std::span(s).subspan(at, n), poses);
      at += n;
    }
    ASSERT_EQ(poses.size(), whole_count) << trial;
    ASSERT_EQ(status, whole_status) << trial;
    if (!poses.empty()) {
      // Bytewise: a corrupted double may be NaN, which never compares equal.
      ASSERT_EQ(std::memcmp(poses.back().position.data(), whole_last.position.data(),
                            sizeof(whole_last.position)),
                0);
      ASSERT_EQ(poses.back().sender, whole_last.sender);
    }
    ASSERT_LE(p.pending_bytes(), vrpn::kMaxMessageBytes + 100);
  }
}

}  // namespace
}  // namespace wingswarm::mocap
