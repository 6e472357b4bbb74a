#pragma once
// Writes NatNet packets in the exact layouts of shared/reference/protocols.md (the inverse of
// natnet_protocol.hpp): what the simulated lab's Motive server sends (sim_world/src/lab_io.hpp),
// and the tests' server, round-trip tests and fuzz seeds. The filler sections of FrameContent
// (marker sets, skeletons, ...) exercise a parser; a server that has none leaves them at 0.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "natnet_protocol.hpp"

namespace wingswarm::mocap::natnet {

/// Appends little-endian fields to a byte vector.
class LittleEndianWriter {
 public:
  template <class T>
  void put(T value) {
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    const std::size_t at = bytes.size();
    bytes.resize(at + sizeof(T));
    for (std::size_t i = 0; i < sizeof(T); ++i) bytes[at + i] = raw[i];  // little-endian host
  }
  void put_string(const std::string& s) {
    for (char c : s) bytes.push_back(static_cast<std::uint8_t>(c));
    bytes.push_back(0);
  }
  /// Reserves an i32 to be filled by end_size(): a 4.1+ section byte count.
  std::size_t begin_size() {
    put<std::int32_t>(0);
    return bytes.size();
  }
  void end_size(std::size_t begin) {
    const auto n = static_cast<std::int32_t>(bytes.size() - begin);
    std::memcpy(bytes.data() + begin - 4, &n, 4);
  }
  std::vector<std::uint8_t> bytes;
};

/// Content of a frame to encode (rigid bodies plus filler sections to exercise the parser).
struct FrameContent {
  std::int32_t frame_number = 0;
  std::vector<RigidBodyPose> rigid_bodies;
  int marker_sets = 0;        ///< each with 2 markers
  int unlabeled_markers = 0;
  int skeletons = 0;          ///< each with 2 rigid bodies
  int assets = 0;             ///< 4.1+ only; each with 1 rigid body and 2 markers
  int labeled_markers = 0;
  int force_plates = 0;       ///< each with 2 channels of 3 frames
  int devices = 0;            ///< each with 1 channel of 2 frames
  double timestamp = 0.0;
  std::uint64_t mid_exposure = 0, data_received = 0, transmit = 0;
  std::int16_t frame_params = 0;
};

inline void put_rigid_body(LittleEndianWriter& w, const RigidBodyPose& b) {
  w.put(b.id);
  for (float x : b.position) w.put(x);
  for (float x : b.quaternion) w.put(x);
  w.put(b.mean_error);
  w.put(b.params);
}

/// A FRAMEOFDATA packet (header included) for `version`.
inline std::vector<std::uint8_t> encode_frame(const FrameContent& f, const Version& v) {
  const bool sized = v.has_section_sizes();
  LittleEndianWriter w;
  w.put<std::uint16_t>(static_cast<std::uint16_t>(MessageId::kFrameOfData));
  w.put<std::uint16_t>(0);  // payload size, filled at the end
  w.put(f.frame_number);
  auto section = [&](int count, auto&& body) {
    w.put<std::int32_t>(count);
    const std::size_t at = sized ? w.begin_size() : 0;
    for (int i = 0; i < count; ++i) body(i);
    if (sized) w.end_size(at);
  };
  section(f.marker_sets, [&](int i) {
    w.put_string("markerset" + std::to_string(i));
    w.put<std::int32_t>(2);
    for (int k = 0; k < 6; ++k) w.put<float>(0.1F * static_cast<float>(k));
  });
  section(f.unlabeled_markers, [&](int i) {
    for (int k = 0; k < 3; ++k) w.put<float>(static_cast<float>(i + k));
  });
  section(static_cast<int>(f.rigid_bodies.size()),
          [&](int i) { put_rigid_body(w, f.rigid_bodies[static_cast<std::size_t>(i)]); });
  section(f.skeletons, [&](int i) {
    w.put<std::int32_t>(100 + i);
    w.put<std::int32_t>(2);
    RigidBodyPose b;
    b.quaternion = {0, 0, 0, 1};
    put_rigid_body(w, b);
    put_rigid_body(w, b);
  });
  if (sized) {
    section(f.assets, [&](int i) {
      w.put<std::int32_t>(200 + i);
      w.put<std::int32_t>(1);
      RigidBodyPose b;
      put_rigid_body(w, b);
      w.put<std::int32_t>(2);
      for (int m = 0; m < 2; ++m) {
        w.put<std::int32_t>(m);
        for (int k = 0; k < 4; ++k) w.put<float>(0.5F);
        w.put<std::int16_t>(0);
        w.put<float>(0.25F);
      }
    });
  }
  section(f.labeled_markers, [&](int i) {
    w.put<std::int32_t>(i);
    for (int k = 0; k < 4; ++k) w.put<float>(0.5F);
    w.put<std::int16_t>(0x0A);
    w.put<float>(0.001F);
  });
  section(f.force_plates, [&](int i) {
    w.put<std::int32_t>(i);
    w.put<std::int32_t>(2);
    for (int c = 0; c < 2; ++c) {
      w.put<std::int32_t>(3);
      for (int k = 0; k < 3; ++k) w.put<float>(1.0F);
    }
  });
  section(f.devices, [&](int i) {
    w.put<std::int32_t>(i);
    w.put<std::int32_t>(1);
    w.put<std::int32_t>(2);
    w.put<float>(1.0F);
    w.put<float>(2.0F);
  });
  w.put<std::uint32_t>(0);  // timecode
  w.put<std::uint32_t>(0);  // timecode sub
  w.put(f.timestamp);
  w.put(f.mid_exposure);
  w.put(f.data_received);
  w.put(f.transmit);
  if (sized) {
    w.put<std::uint32_t>(0);
    w.put<std::uint32_t>(0);
  }
  w.put(f.frame_params);
  w.put<std::int32_t>(0);  // end tag
  const auto size = static_cast<std::uint16_t>(w.bytes.size() - kHeaderBytes);
  std::memcpy(w.bytes.data() + 2, &size, 2);
  return w.bytes;
}

/// What a server says of itself in SERVERINFO (application version 3.1, as Motive 3.1 does); the
/// multicast group from its dotted text (239.255.42.99 if the text is not one).
inline ServerInfo make_server_info(const std::string& name, const Version& natnet_version,
                                   std::uint64_t clock_frequency, std::uint16_t data_port,
                                   bool multicast, const std::string& group) {
  ServerInfo info;
  info.application_name = name;
  info.application_version = {3, 1, 0, 0};
  info.natnet_version = natnet_version;
  info.clock_frequency = clock_frequency;
  info.data_port = data_port;
  info.multicast = multicast;
  info.multicast_group = {239, 255, 42, 99};
  unsigned a = 0, b = 0, c = 0, d = 0;
  char tail = 0;
  if (std::sscanf(group.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) == 4 && a < 256 &&
      b < 256 && c < 256 && d < 256) {
    info.multicast_group = {static_cast<std::uint8_t>(a), static_cast<std::uint8_t>(b),
                            static_cast<std::uint8_t>(c), static_cast<std::uint8_t>(d)};
  }
  return info;
}

/// A SERVERINFO packet (header included).
inline std::vector<std::uint8_t> encode_server_info(const ServerInfo& info) {
  LittleEndianWriter w;
  w.put<std::uint16_t>(static_cast<std::uint16_t>(MessageId::kServerInfo));
  w.put<std::uint16_t>(static_cast<std::uint16_t>(kServerInfoBytes));
  std::vector<std::uint8_t> name(256, 0);
  std::memcpy(name.data(), info.application_name.data(), std::min<std::size_t>(255, info.application_name.size()));
  w.bytes.insert(w.bytes.end(), name.begin(), name.end());
  const auto put_version = [&](const Version& v) {
    w.put(v.major);
    w.put(v.minor);
    w.put(v.build);
    w.put(v.revision);
  };
  put_version(info.application_version);
  put_version(info.natnet_version);
  w.put(info.clock_frequency);
  w.put(info.data_port);
  w.put<std::uint8_t>(info.multicast ? 1 : 0);
  for (auto b : info.multicast_group) w.put(b);
  return w.bytes;
}

/// An ECHORESPONSE packet (header included): the request's value and the server clock [ticks].
inline std::vector<std::uint8_t> encode_echo_response(std::uint64_t request,
                                                      std::uint64_t server_ticks) {
  LittleEndianWriter w;
  w.put<std::uint16_t>(static_cast<std::uint16_t>(MessageId::kEchoResponse));
  w.put<std::uint16_t>(static_cast<std::uint16_t>(kEchoResponseBytes));
  w.put(request);
  w.put(server_ticks);
  return w.bytes;
}

/// A MODELDEF packet with one marker set, the given rigid bodies, and (4.1+) one dataset of an
/// unused type (a camera) that the parser must skip by its byte size.
inline std::vector<std::uint8_t> encode_model_definitions(
    const std::vector<RigidBodyDescription>& bodies, const Version& v) {
  const bool sized = v.has_section_sizes();
  LittleEndianWriter w;
  w.put<std::uint16_t>(static_cast<std::uint16_t>(MessageId::kModelDef));
  w.put<std::uint16_t>(0);
  w.put<std::int32_t>(static_cast<std::int32_t>(bodies.size()) + 1 + (sized ? 1 : 0));
  const auto dataset = [&](std::int32_t type, auto&& body) {
    w.put(type);
    const std::size_t at = sized ? w.begin_size() : 0;
    body();
    if (sized) w.end_size(at);
  };
  dataset(0, [&] {
    w.put_string("all");
    w.put<std::int32_t>(2);
    w.put_string("m1");
    w.put_string("m2");
  });
  for (const auto& b : bodies) {
    dataset(1, [&] {
      w.put_string(b.name);
      w.put(b.id);
      w.put(b.parent_id);
      for (float x : b.offset) w.put(x);
      if (v.at_least(3, 0)) {
        w.put<std::int32_t>(3);
        for (int k = 0; k < 9; ++k) w.put<float>(0.01F * static_cast<float>(k));
        for (int k = 0; k < 3; ++k) w.put<std::int32_t>(k);
        if (v.at_least(4, 0)) {
          for (int k = 0; k < 3; ++k) w.put_string(b.name + "_" + std::to_string(k));
        }
      }
    });
  }
  if (sized) {
    dataset(5, [&] {  // camera: name, position, orientation
      w.put_string("cam0");
      for (int k = 0; k < 7; ++k) w.put<float>(0.0F);
    });
  }
  const auto size = static_cast<std::uint16_t>(w.bytes.size() - kHeaderBytes);
  std::memcpy(w.bytes.data() + 2, &size, 2);
  return w.bytes;
}

}  // namespace wingswarm::mocap::natnet
