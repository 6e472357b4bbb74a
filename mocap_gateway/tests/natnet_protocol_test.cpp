// NatNet parsing: the recorded Motive frame, round trips of every supported layout, and the
// rejection of packets whose lengths or counts lie.

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "natnet_encoder.hpp"
#include "natnet_protocol.hpp"

namespace wingswarm::mocap::natnet {
namespace {

std::vector<std::uint8_t> recorded_frame() {
  const std::string path =
      std::string(WINGSWARM_MOCAP_TEST_DATA) + "/mocapframe_packet_v3.bin";
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

constexpr Version kV30{3, 0, 0, 0};
constexpr Version kV40{4, 0, 0, 0};
constexpr Version kV41{4, 1, 0, 0};
constexpr Version kV42{4, 2, 0, 0};

TEST(NatNetRecordedFrame, ParsesToTheDocumentedValuesConsumingEveryByte) {
  // GIVEN the 336-byte NatNet 3.0 frame recorded from Motive
  const auto bytes = recorded_frame();
  ASSERT_EQ(bytes.size(), 336u);
  // WHEN it is split and parsed as 3.0
  Packet packet;
  ASSERT_EQ(split_packet(bytes, packet), ParseError::kNone);
  EXPECT_EQ(packet.id, static_cast<std::uint16_t>(MessageId::kFrameOfData));
  EXPECT_EQ(packet.payload.size(), 332u);
  FrameOfData f;
  // parse_frame_of_data rejects trailing bytes, so success means every byte was consumed.
  ASSERT_EQ(parse_frame_of_data(packet.payload, kV30, f), ParseError::kNone);
  // THEN every value is the one in shared/reference/protocols.md (to its printed digits)
  EXPECT_EQ(f.frame_number, 162734);
  EXPECT_EQ(f.marker_set_count, 0u);
  EXPECT_EQ(f.unlabeled_marker_count, 5u);
  ASSERT_EQ(f.rigid_bodies.size(), 1u);
  const auto& b = f.rigid_bodies[0];
  EXPECT_EQ(b.id, 2);
  EXPECT_NEAR(b.position[0], 0.1744, 5e-5);
  EXPECT_NEAR(b.position[1], 1.4471, 5e-5);
  EXPECT_NEAR(b.position[2], -0.7343, 5e-5);
  EXPECT_NEAR(b.quaternion[0], -0.0546, 5e-5);
  EXPECT_NEAR(b.quaternion[1], 0.5099, 5e-5);
  EXPECT_NEAR(b.quaternion[2], 0.0437, 5e-5);
  EXPECT_NEAR(b.quaternion[3], -0.8574, 5e-5);
  EXPECT_NEAR(b.mean_error, 5.15e-4, 5e-7);
  EXPECT_EQ(b.params, 1);
  EXPECT_TRUE(b.tracking_valid());
  EXPECT_EQ(f.skeleton_count, 0u);
  EXPECT_EQ(f.labeled_marker_count, 6u);
  EXPECT_EQ(f.force_plate_count, 0u);
  EXPECT_EQ(f.device_count, 0u);
  EXPECT_NEAR(f.timestamp, 1356.1167, 5e-5);
  // The latency fields are increasing server ticks: mid-exposure <= received <= transmit.
  EXPECT_EQ(f.camera_mid_exposure, 1416497730518u);
  EXPECT_EQ(f.camera_data_received, 1416497745808u);
  EXPECT_EQ(f.transmit, 1416497748722u);
  EXPECT_EQ(f.frame_params, 0);
}

TEST(NatNetRecordedFrame, EveryTruncationIsRejected) {
  const auto bytes = recorded_frame();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    Packet packet;
    EXPECT_NE(split_packet(std::span(bytes).first(n), packet), ParseError::kNone) << n;
    // The payload cut short (its header claiming more) is rejected by the frame parser too.
    if (n >= kHeaderBytes) {
      FrameOfData f;
      EXPECT_NE(parse_frame_of_data(std::span(bytes).subspan(4, n - 4), kV30, f),
                ParseError::kNone)
          << n;
    }
  }
}

TEST(NatNetRecordedFrame, AnExtraByteIsRejected) {
  auto bytes = recorded_frame();
  bytes.push_back(0);
  Packet packet;
  EXPECT_EQ(split_packet(bytes, packet), ParseError::kLengthMismatch);
  FrameOfData f;
  EXPECT_EQ(parse_frame_of_data(std::span(bytes).subspan(4), kV30, f), ParseError::kTrailingBytes);
}

TEST(NatNetRecordedFrame, ALyingRigidBodyCountIsRejectedBeforeReading) {
  auto bytes = recorded_frame();
  // The rigid-body count is at offset 0x4c; claim far more bodies than the packet holds.
  bytes[0x4c] = 0xFF;
  bytes[0x4d] = 0xFF;
  FrameOfData f;
  EXPECT_EQ(parse_frame_of_data(std::span(bytes).subspan(4), kV30, f), ParseError::kBadCount);
  bytes[0x4c] = 0xFF;
  bytes[0x4f] = 0xFF;  // negative
  EXPECT_EQ(parse_frame_of_data(std::span(bytes).subspan(4), kV30, f), ParseError::kBadCount);
}

TEST(NatNetRecordedFrame, VersionsBefore3AreUnsupported) {
  const auto bytes = recorded_frame();
  FrameOfData f;
  EXPECT_EQ(parse_frame_of_data(std::span(bytes).subspan(4), Version{2, 10, 0, 0}, f),
            ParseError::kUnsupportedVersion);
}

FrameContent rich_frame() {
  FrameContent c;
  c.frame_number = 4711;
  RigidBodyPose a;
  a.id = 1;
  a.position = {1.5F, -2.25F, 3.125F};
  a.quaternion = {0.0F, 0.6F, 0.0F, 0.8F};
  a.mean_error = 1e-4F;
  a.params = 1;
  RigidBodyPose b = a;
  b.id = 7;
  b.params = 0;
  c.rigid_bodies = {a, b};
  c.marker_sets = 2;
  c.unlabeled_markers = 3;
  c.skeletons = 1;
  c.assets = 2;
  c.labeled_markers = 4;
  c.force_plates = 1;
  c.devices = 2;
  c.timestamp = 12.5;
  c.mid_exposure = 1000;
  c.data_received = 1100;
  c.transmit = 1200;
  c.frame_params = 3;
  return c;
}

class NatNetLayout : public ::testing::TestWithParam<Version> {};

TEST_P(NatNetLayout, EncodedFrameRoundTrips) {
  const Version v = GetParam();
  const auto content = rich_frame();
  const auto bytes = encode_frame(content, v);
  Packet packet;
  ASSERT_EQ(split_packet(bytes, packet), ParseError::kNone);
  FrameOfData f;
  ASSERT_EQ(parse_frame_of_data(packet.payload, v, f), ParseError::kNone);
  EXPECT_EQ(f.frame_number, 4711);
  ASSERT_EQ(f.rigid_bodies.size(), 2u);
  EXPECT_EQ(f.rigid_bodies[0].position, content.rigid_bodies[0].position);
  EXPECT_EQ(f.rigid_bodies[0].quaternion, content.rigid_bodies[0].quaternion);
  EXPECT_TRUE(f.rigid_bodies[0].tracking_valid());
  EXPECT_EQ(f.rigid_bodies[1].id, 7);
  EXPECT_FALSE(f.rigid_bodies[1].tracking_valid());
  EXPECT_EQ(f.marker_set_count, 2u);
  EXPECT_EQ(f.unlabeled_marker_count, 3u);
  EXPECT_EQ(f.skeleton_count, 1u);
  EXPECT_EQ(f.asset_count, v.has_section_sizes() ? 2u : 0u);
  EXPECT_EQ(f.labeled_marker_count, 4u);
  EXPECT_EQ(f.force_plate_count, 1u);
  EXPECT_EQ(f.device_count, 2u);
  EXPECT_EQ(f.timestamp, 12.5);
  EXPECT_EQ(f.camera_mid_exposure, 1000u);
  EXPECT_EQ(f.transmit, 1200u);
  EXPECT_EQ(f.frame_params, 3);
}

TEST_P(NatNetLayout, AFrameParsedWithTheOtherLayoutIsRejected) {
  // 4.1 adds section byte counts: reading one layout as the other cannot add up.
  const Version v = GetParam();
  const Version other = v.has_section_sizes() ? kV30 : kV41;
  const auto bytes = encode_frame(rich_frame(), v);
  FrameOfData f;
  EXPECT_NE(parse_frame_of_data(std::span(bytes).subspan(4), other, f), ParseError::kNone);
}

TEST_P(NatNetLayout, ModelDefinitionsGiveRigidBodyNames) {
  const Version v = GetParam();
  const auto bytes = encode_model_definitions(
      {{"Alpha", 1, -1, {0.0F, 0.1F, 0.0F}}, {"Bravo", 2, -1, {}}}, v);
  Packet packet;
  ASSERT_EQ(split_packet(bytes, packet), ParseError::kNone);
  ModelDefinitions defs;
  ASSERT_EQ(parse_model_definitions(packet.payload, v, defs), ParseError::kNone);
  ASSERT_EQ(defs.rigid_bodies.size(), 2u);
  EXPECT_EQ(defs.rigid_bodies[0].name, "Alpha");
  EXPECT_EQ(defs.rigid_bodies[0].id, 1);
  EXPECT_FLOAT_EQ(defs.rigid_bodies[0].offset[1], 0.1F);
  EXPECT_EQ(defs.rigid_bodies[1].name, "Bravo");
  EXPECT_TRUE(defs.complete);
}

TEST_P(NatNetLayout, EveryTruncationOfAFrameOrModelDefIsRejected) {
  const Version v = GetParam();
  const auto frame = encode_frame(rich_frame(), v);
  const auto defs = encode_model_definitions({{"Alpha", 1, -1, {}}}, v);
  for (std::size_t n = 0; n + 4 < frame.size(); ++n) {
    FrameOfData f;
    EXPECT_NE(parse_frame_of_data(std::span(frame).subspan(4, n), v, f), ParseError::kNone) << n;
  }
  for (std::size_t n = 0; n + 4 < defs.size(); ++n) {
    ModelDefinitions d;
    EXPECT_NE(parse_model_definitions(std::span(defs).subspan(4, n), v, d), ParseError::kNone)
        << n;
  }
}

INSTANTIATE_TEST_SUITE_P(Versions, NatNetLayout, ::testing::Values(kV30, kV40, kV41, kV42),
                         [](const ::testing::TestParamInfo<Version>& param_info) {
                           return "v" + std::to_string(param_info.param.major) +
                                  std::to_string(param_info.param.minor);
                         });

TEST(NatNetSectionSizes, ALyingSectionByteCountIsRejected) {
  auto bytes = encode_frame(rich_frame(), kV41);
  // The marker-set byte count follows the frame number and the marker-set count.
  bytes[4 + 8] ^= 0x01;
  FrameOfData f;
  EXPECT_EQ(parse_frame_of_data(std::span(bytes).subspan(4), kV41, f), ParseError::kSectionSize);
}

TEST(NatNetModelDefinitions, AnUnknownPre41DatasetStopsParsingButKeepsEarlierBodies) {
  auto bytes = encode_model_definitions({{"Alpha", 1, -1, {}}}, kV30);
  // Append a force-plate dataset (type 3), whose 3.x layout we do not parse, and bump the count.
  bytes.insert(bytes.end(), {3, 0, 0, 0, 9, 9, 9, 9});
  bytes[4] += 1;
  ModelDefinitions defs;
  EXPECT_EQ(parse_model_definitions(std::span(bytes).subspan(4), kV30, defs), ParseError::kNone);
  EXPECT_FALSE(defs.complete);
  ASSERT_EQ(defs.rigid_bodies.size(), 1u);
  EXPECT_EQ(defs.rigid_bodies[0].name, "Alpha");
}

TEST(NatNetModelDefinitions, ANameWithoutItsNulIsRejected) {
  LittleEndianWriter w;
  w.put<std::int32_t>(1);
  w.put<std::int32_t>(1);
  for (char c : std::string("NoTerminator")) w.put(c);
  ModelDefinitions defs;
  EXPECT_EQ(parse_model_definitions(w.bytes, kV30, defs), ParseError::kBadString);
}

TEST(NatNetServerInfo, RoundTripsAndRejectsWrongSizes) {
  ServerInfo info;
  info.application_name = "Motive";
  info.application_version = {3, 1, 0, 0};
  info.natnet_version = {4, 1, 0, 0};
  info.clock_frequency = 10000000;
  info.data_port = 1511;
  info.multicast = true;
  info.multicast_group = {239, 255, 42, 99};
  const auto bytes = encode_server_info(info);
  ASSERT_EQ(bytes.size(), 4 + kServerInfoBytes);
  Packet packet;
  ASSERT_EQ(split_packet(bytes, packet), ParseError::kNone);
  ServerInfo parsed;
  ASSERT_EQ(parse_server_info(packet.payload, parsed), ParseError::kNone);
  EXPECT_EQ(parsed.application_name, "Motive");
  EXPECT_EQ(parsed.natnet_version, (Version{4, 1, 0, 0}));
  EXPECT_EQ(parsed.clock_frequency, 10000000u);
  EXPECT_EQ(parsed.data_port, 1511);
  EXPECT_TRUE(parsed.multicast);
  EXPECT_EQ(parsed.multicast_group, info.multicast_group);
  EXPECT_EQ(parse_server_info(packet.payload.first(278), parsed), ParseError::kTruncated);
  std::vector<std::uint8_t> longer(packet.payload.begin(), packet.payload.end());
  longer.push_back(0);
  EXPECT_EQ(parse_server_info(longer, parsed), ParseError::kTrailingBytes);
  std::vector<std::uint8_t> unterminated(packet.payload.begin(), packet.payload.end());
  std::fill(unterminated.begin(), unterminated.begin() + 256, 'A');
  EXPECT_EQ(parse_server_info(unterminated, parsed), ParseError::kBadString);
}

TEST(NatNetClientHello, ConnectIsTheSdksPayloadByteForByte) {
  // The SDK's NatNetLib 3.0 with Motive 2.1: message 0, 264 bytes, "NatNetLib" zero-padded to
  // 256 bytes, then 3.0.0.0 twice.
  const auto bytes = encode_client_hello(MessageId::kConnect, ClientHello{});
  ASSERT_EQ(bytes.size(), 4u + 264u);
  EXPECT_EQ(bytes[0], 0);
  EXPECT_EQ(bytes[1], 0);
  EXPECT_EQ(bytes[2], 264 & 0xFF);
  EXPECT_EQ(bytes[3], 264 >> 8);
  const std::string name(bytes.begin() + 4, bytes.begin() + 4 + 9);
  EXPECT_EQ(name, "NatNetLib");
  for (std::size_t i = 4 + 9; i < 4 + 256; ++i) ASSERT_EQ(bytes[i], 0) << i;
  const std::vector<std::uint8_t> versions(bytes.begin() + 260, bytes.end());
  EXPECT_EQ(versions, (std::vector<std::uint8_t>{3, 0, 0, 0, 3, 0, 0, 0}));
  // DISCOVERY is the same payload under message 14; it parses back.
  ClientHello hello;
  hello.natnet_version = {4, 1, 0, 0};
  const auto discovery = encode_client_hello(MessageId::kDiscovery, hello);
  Packet packet;
  ASSERT_EQ(split_packet(discovery, packet), ParseError::kNone);
  EXPECT_EQ(packet.id, 14);
  ClientHello back;
  ASSERT_EQ(parse_client_hello(packet.payload, back), ParseError::kNone);
  EXPECT_EQ(back.application_name, "NatNetLib");
  EXPECT_EQ(back.natnet_version, (Version{4, 1, 0, 0}));
  EXPECT_EQ(parse_client_hello(packet.payload.first(263), back), ParseError::kTruncated);
}

TEST(NatNetEcho, RequestCarriesItsValueAndTheResponseIsReadExactly) {
  const auto request = encode_echo_request(0x0102030405060708ULL);
  EXPECT_EQ(request, (std::array<std::uint8_t, 12>{12, 0, 8, 0, 8, 7, 6, 5, 4, 3, 2, 1}));
  std::vector<std::uint8_t> payload(16);
  for (std::size_t i = 0; i < 8; ++i) payload[i] = request[4 + i];
  payload[8] = 0x10;  // server ticks 16
  EchoResponse r;
  ASSERT_EQ(parse_echo_response(payload, r), ParseError::kNone);
  EXPECT_EQ(r.request, 0x0102030405060708ULL);
  EXPECT_EQ(r.server_ticks, 16u);
  payload.push_back(0);
  EXPECT_EQ(parse_echo_response(payload, r), ParseError::kTrailingBytes);
  payload.resize(15);
  EXPECT_EQ(parse_echo_response(payload, r), ParseError::kTruncated);
}

TEST(NatNetPacket, HeaderLengthMustMatchTheDatagram) {
  const std::vector<std::uint8_t> lying = {7, 0, 10, 0, 1, 2, 3};  // claims 10, carries 3
  Packet packet;
  EXPECT_EQ(split_packet(lying, packet), ParseError::kLengthMismatch);
  const std::vector<std::uint8_t> bare = {10, 0, 0, 0};
  ASSERT_EQ(split_packet(bare, packet), ParseError::kNone);
  EXPECT_EQ(packet.id, 10);
  EXPECT_TRUE(packet.payload.empty());
  EXPECT_EQ(encode_request(MessageId::kKeepAlive), (std::array<std::uint8_t, 4>{10, 0, 0, 0}));
  const std::vector<std::uint8_t> oversized(kMaxPacketBytes + 1, 0);
  EXPECT_EQ(split_packet(oversized, packet), ParseError::kLengthMismatch);
}

}  // namespace
}  // namespace wingswarm::mocap::natnet
