#include "natnet_protocol.hpp"

#include <algorithm>

#include "byte_reader.hpp"

namespace wingswarm::mocap::natnet {

namespace {

// Largest counts a well-formed stream could carry; anything above is a lying field.
constexpr std::size_t kMaxItems = 100000;
// Longest name (marker set, rigid body) accepted [characters]; the SDK uses 256-byte buffers.
constexpr std::size_t kMaxNameLength = 255;

// Reads a section count and, from 4.1, the section's byte count that follows it.
struct Section {
  std::size_t count = 0;
  std::size_t begin = 0;         // offset of the first item
  std::int64_t byte_size = -1;   // -1 before 4.1
};

Section read_section(LittleEndianReader& r, const Version& v, std::size_t min_item_bytes) {
  Section s;
  const auto n = r.read<std::int32_t>();
  if (v.has_section_sizes()) s.byte_size = r.read<std::int32_t>();
  if (!r.ok() || n < 0 || static_cast<std::size_t>(n) > kMaxItems ||
      static_cast<std::size_t>(n) * min_item_bytes > r.remaining() || s.byte_size < -1 ||
      (v.has_section_sizes() && s.byte_size < 0)) {
    r.fail();
    return s;
  }
  s.count = static_cast<std::size_t>(n);
  s.begin = r.offset();
  return s;
}

// The error for a section whose content was read: a 4.1+ byte count must match exactly.
ParseError end_section(const LittleEndianReader& r, const Section& s) {
  if (!r.ok()) return ParseError::kTruncated;
  if (s.byte_size >= 0 && r.offset() - s.begin != static_cast<std::size_t>(s.byte_size)) {
    return ParseError::kSectionSize;
  }
  return ParseError::kNone;
}

RigidBodyPose read_rigid_body(LittleEndianReader& r) {
  RigidBodyPose b;
  b.id = r.read<std::int32_t>();
  for (auto& x : b.position) x = r.read<float>();
  for (auto& x : b.quaternion) x = r.read<float>();
  b.mean_error = r.read<float>();
  b.params = r.read<std::int16_t>();
  return b;
}

// i32 id, i32 n, n x (i32 frames, frames x f32): force plates and devices share this layout.
void skip_channel_items(LittleEndianReader& r, std::size_t count) {
  for (std::size_t i = 0; i < count && r.ok(); ++i) {
    r.skip(4);  // id
    const std::size_t channels = r.read_count(4, kMaxItems);
    for (std::size_t c = 0; c < channels && r.ok(); ++c) {
      const std::size_t frames = r.read_count(4, kMaxItems);
      r.skip(frames * 4);
    }
  }
}

Version read_version(LittleEndianReader& r) {
  Version v;
  v.major = r.read<std::uint8_t>();
  v.minor = r.read<std::uint8_t>();
  v.build = r.read<std::uint8_t>();
  v.revision = r.read<std::uint8_t>();
  return v;
}

// Maps a reader failure to the most specific error we know of.
ParseError reader_error(const LittleEndianReader& r, ParseError fallback) {
  return r.ok() ? ParseError::kNone : fallback;
}

}  // namespace

std::string_view to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::kNone: return "none";
    case ParseError::kTruncated: return "truncated";
    case ParseError::kLengthMismatch: return "length mismatch";
    case ParseError::kBadCount: return "bad count";
    case ParseError::kBadString: return "bad string";
    case ParseError::kSectionSize: return "section size mismatch";
    case ParseError::kTrailingBytes: return "trailing bytes";
    case ParseError::kBadEndTag: return "bad end tag";
    case ParseError::kUnsupportedVersion: return "unsupported version";
  }
  return "unknown";
}

ParseError split_packet(std::span<const std::uint8_t> datagram, Packet& out) noexcept {
  if (datagram.size() < kHeaderBytes) return ParseError::kTruncated;
  if (datagram.size() > kMaxPacketBytes) return ParseError::kLengthMismatch;
  LittleEndianReader r(datagram);
  out.id = r.read<std::uint16_t>();
  const auto size = r.read<std::uint16_t>();
  if (static_cast<std::size_t>(size) != r.remaining()) return ParseError::kLengthMismatch;
  out.payload = datagram.subspan(kHeaderBytes);
  return ParseError::kNone;
}

ParseError parse_server_info(std::span<const std::uint8_t> payload, ServerInfo& out) {
  if (payload.size() < kServerInfoBytes) return ParseError::kTruncated;
  if (payload.size() > kServerInfoBytes) return ParseError::kTrailingBytes;
  LittleEndianReader r(payload);
  // The name field is a fixed 256-byte buffer holding a NUL-terminated string.
  const auto* name = reinterpret_cast<const char*>(payload.data());  // NOLINT: bytes as chars
  std::size_t name_length = 0;
  while (name_length < 256 && name[name_length] != '\0') ++name_length;
  if (name_length == 256) return ParseError::kBadString;
  out.application_name.assign(name, name_length);
  r.skip(256);
  out.application_version = read_version(r);
  out.natnet_version = read_version(r);
  out.clock_frequency = r.read<std::uint64_t>();
  out.data_port = r.read<std::uint16_t>();
  out.multicast = r.read<std::uint8_t>() != 0;
  for (auto& b : out.multicast_group) b = r.read<std::uint8_t>();
  if (!r.ok()) return ParseError::kTruncated;
  return ParseError::kNone;
}

ParseError parse_frame_of_data(std::span<const std::uint8_t> payload, const Version& v,
                               FrameOfData& out) {
  if (!v.at_least(3, 0)) return ParseError::kUnsupportedVersion;
  LittleEndianReader r(payload);
  out = FrameOfData{};
  out.frame_number = r.read<std::int32_t>();
  if (!r.ok()) return ParseError::kTruncated;

  // Marker sets: name, i32 n, n x f32x3.
  {
    const Section s = read_section(r, v, 1 + 4);
    if (!r.ok()) return ParseError::kBadCount;
    for (std::size_t i = 0; i < s.count && r.ok(); ++i) {
      r.read_c_string(kMaxNameLength);
      if (!r.ok()) return ParseError::kBadString;
      const std::size_t n = r.read_count(12, kMaxItems);
      if (!r.ok()) return ParseError::kBadCount;
      r.skip(n * 12);
    }
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    out.marker_set_count = s.count;
  }
  // Legacy unlabeled markers: n x f32x3.
  {
    const Section s = read_section(r, v, 12);
    if (!r.ok()) return ParseError::kBadCount;
    r.skip(s.count * 12);
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    out.unlabeled_marker_count = s.count;
  }
  // Rigid bodies.
  {
    const Section s = read_section(r, v, kRigidBodyBytes);
    if (!r.ok()) return ParseError::kBadCount;
    out.rigid_bodies.reserve(s.count);
    for (std::size_t i = 0; i < s.count && r.ok(); ++i) out.rigid_bodies.push_back(read_rigid_body(r));
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
  }
  // Skeletons: i32 id, i32 n, n rigid bodies.
  {
    const Section s = read_section(r, v, 8);
    if (!r.ok()) return ParseError::kBadCount;
    for (std::size_t i = 0; i < s.count && r.ok(); ++i) {
      r.skip(4);
      const std::size_t n = r.read_count(kRigidBodyBytes, kMaxItems);
      if (!r.ok()) return ParseError::kBadCount;
      r.skip(n * kRigidBodyBytes);
    }
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    out.skeleton_count = s.count;
  }
  // Assets (4.1+): i32 id, i32 n rigid bodies (38 bytes each), i32 m markers (26 bytes each).
  if (v.has_section_sizes()) {
    const Section s = read_section(r, v, 12);
    if (!r.ok()) return ParseError::kBadCount;
    for (std::size_t i = 0; i < s.count && r.ok(); ++i) {
      r.skip(4);
      const std::size_t n = r.read_count(kRigidBodyBytes, kMaxItems);
      r.skip(n * kRigidBodyBytes);
      const std::size_t m = r.read_count(kLabeledMarkerBytes, kMaxItems);
      r.skip(m * kLabeledMarkerBytes);
      if (!r.ok()) return ParseError::kBadCount;
    }
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    out.asset_count = s.count;
  }
  // Labeled markers.
  {
    const Section s = read_section(r, v, kLabeledMarkerBytes);
    if (!r.ok()) return ParseError::kBadCount;
    r.skip(s.count * kLabeledMarkerBytes);
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    out.labeled_marker_count = s.count;
  }
  // Force plates, then devices.
  for (std::size_t* count : {&out.force_plate_count, &out.device_count}) {
    const Section s = read_section(r, v, 8);
    if (!r.ok()) return ParseError::kBadCount;
    skip_channel_items(r, s.count);
    if (!r.ok()) return ParseError::kBadCount;
    if (const auto e = end_section(r, s); e != ParseError::kNone) return e;
    *count = s.count;
  }
  out.timecode = r.read<std::uint32_t>();
  out.timecode_sub = r.read<std::uint32_t>();
  out.timestamp = r.read<double>();
  out.camera_mid_exposure = r.read<std::uint64_t>();
  out.camera_data_received = r.read<std::uint64_t>();
  out.transmit = r.read<std::uint64_t>();
  if (v.has_section_sizes()) {
    out.precision_seconds = r.read<std::uint32_t>();
    out.precision_fraction = r.read<std::uint32_t>();
  }
  out.frame_params = r.read<std::int16_t>();
  const auto end_tag = r.read<std::int32_t>();
  if (!r.ok()) return ParseError::kTruncated;
  if (end_tag != 0) return ParseError::kBadEndTag;
  if (r.remaining() != 0) return ParseError::kTrailingBytes;
  return ParseError::kNone;
}

namespace {

// Rigid-body description fields after the dataset type (and 4.1 byte size).
RigidBodyDescription read_rigid_body_description(LittleEndianReader& r, const Version& v,
                                                 ParseError& error) {
  RigidBodyDescription d;
  d.name = std::string(r.read_c_string(kMaxNameLength));
  if (!r.ok()) {
    error = ParseError::kBadString;
    return d;
  }
  d.id = r.read<std::int32_t>();
  d.parent_id = r.read<std::int32_t>();
  for (auto& x : d.offset) x = r.read<float>();
  if (v.at_least(3, 0)) {
    // i32 n, n x f32x3 marker positions, n x i32 required labels, [4.0+] n marker names.
    const std::size_t n = r.read_count(12 + 4, kMaxItems);
    if (!r.ok()) {
      error = ParseError::kBadCount;
      return d;
    }
    r.skip(n * (12 + 4));
    if (v.at_least(4, 0)) {
      for (std::size_t i = 0; i < n && r.ok(); ++i) r.read_c_string(kMaxNameLength);
      if (!r.ok()) {
        error = ParseError::kBadString;
        return d;
      }
    }
  }
  error = reader_error(r, ParseError::kTruncated);
  return d;
}

}  // namespace

ParseError parse_model_definitions(std::span<const std::uint8_t> payload, const Version& v,
                                   ModelDefinitions& out) {
  if (!v.at_least(3, 0)) return ParseError::kUnsupportedVersion;
  out = ModelDefinitions{};
  LittleEndianReader r(payload);
  const std::size_t count = r.read_count(4, kMaxItems);
  if (!r.ok()) return payload.size() < 4 ? ParseError::kTruncated : ParseError::kBadCount;
  for (std::size_t i = 0; i < count; ++i) {
    const auto type = r.read<std::int32_t>();
    std::int64_t byte_size = -1;
    if (v.has_section_sizes()) {
      byte_size = r.read<std::int32_t>();
      if (r.ok() && (byte_size < 0 || static_cast<std::size_t>(byte_size) > r.remaining())) {
        return ParseError::kSectionSize;
      }
    }
    if (!r.ok()) return ParseError::kTruncated;
    const std::size_t begin = r.offset();
    ParseError error = ParseError::kNone;
    if (type == 0) {
      // Marker set: name, i32 n, n marker names.
      r.read_c_string(kMaxNameLength);
      const std::size_t n = r.read_count(1, kMaxItems);
      for (std::size_t m = 0; m < n && r.ok(); ++m) r.read_c_string(kMaxNameLength);
      error = reader_error(r, ParseError::kTruncated);
    } else if (type == 1) {
      auto d = read_rigid_body_description(r, v, error);
      if (error == ParseError::kNone) out.rigid_bodies.push_back(std::move(d));
    } else if (type == 2) {
      // Skeleton: name, i32 id, i32 n, n rigid-body descriptions.
      r.read_c_string(kMaxNameLength);
      r.skip(4);
      const std::size_t n = r.read_count(1 + 4 * 5, kMaxItems);
      for (std::size_t b = 0; b < n && r.ok() && error == ParseError::kNone; ++b) {
        read_rigid_body_description(r, v, error);
      }
      if (error == ParseError::kNone) error = reader_error(r, ParseError::kTruncated);
    } else if (byte_size >= 0) {
      r.skip(static_cast<std::size_t>(byte_size));  // a type we do not use: skip by its size
    } else {
      out.complete = false;  // pre-4.1 layout of a type we do not parse: stop here
      return ParseError::kNone;
    }
    if (error != ParseError::kNone) return error;
    if (byte_size >= 0 && r.offset() - begin != static_cast<std::size_t>(byte_size)) {
      return ParseError::kSectionSize;
    }
  }
  if (r.remaining() != 0) return ParseError::kTrailingBytes;
  return ParseError::kNone;
}

std::array<std::uint8_t, kHeaderBytes> encode_request(MessageId id) noexcept {
  const auto v = static_cast<std::uint16_t>(id);
  return {static_cast<std::uint8_t>(v & 0xFFU), static_cast<std::uint8_t>(v >> 8U), 0, 0};
}

namespace {

void put_u16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(static_cast<std::uint8_t>(v & 0xFFU));
  b.push_back(static_cast<std::uint8_t>(v >> 8U));
}

void put_version(std::vector<std::uint8_t>& b, const Version& v) {
  b.insert(b.end(), {v.major, v.minor, v.build, v.revision});
}

}  // namespace

std::vector<std::uint8_t> encode_client_hello(MessageId id, const ClientHello& hello) {
  std::vector<std::uint8_t> b;
  b.reserve(kHeaderBytes + kClientHelloBytes);
  put_u16(b, static_cast<std::uint16_t>(id));
  put_u16(b, static_cast<std::uint16_t>(kClientHelloBytes));
  const std::size_t name_length = std::min<std::size_t>(hello.application_name.size(), 255);
  b.insert(b.end(), hello.application_name.begin(),
           hello.application_name.begin() + static_cast<std::ptrdiff_t>(name_length));
  b.resize(kHeaderBytes + 256, 0);
  put_version(b, hello.application_version);
  put_version(b, hello.natnet_version);
  return b;
}

ParseError parse_client_hello(std::span<const std::uint8_t> payload, ClientHello& out) {
  if (payload.size() < kClientHelloBytes) return ParseError::kTruncated;
  if (payload.size() > kClientHelloBytes) return ParseError::kTrailingBytes;
  LittleEndianReader r(payload);
  const std::string_view name = r.read_c_string(255);
  if (!r.ok()) return ParseError::kBadString;
  out.application_name = std::string(name);
  r = LittleEndianReader(payload);
  r.skip(256);
  out.application_version = read_version(r);
  out.natnet_version = read_version(r);
  return r.ok() ? ParseError::kNone : ParseError::kTruncated;
}

std::array<std::uint8_t, kHeaderBytes + kEchoRequestBytes> encode_echo_request(
    std::uint64_t value) noexcept {
  std::array<std::uint8_t, kHeaderBytes + kEchoRequestBytes> b{};
  const auto id = static_cast<std::uint16_t>(MessageId::kEchoRequest);
  b[0] = static_cast<std::uint8_t>(id & 0xFFU);
  b[1] = static_cast<std::uint8_t>(id >> 8U);
  b[2] = static_cast<std::uint8_t>(kEchoRequestBytes);
  for (std::size_t i = 0; i < 8; ++i) {
    b[kHeaderBytes + i] = static_cast<std::uint8_t>(value >> (8 * i));
  }
  return b;
}

ParseError parse_echo_response(std::span<const std::uint8_t> payload,
                               EchoResponse& out) noexcept {
  if (payload.size() < kEchoResponseBytes) return ParseError::kTruncated;
  if (payload.size() > kEchoResponseBytes) return ParseError::kTrailingBytes;
  LittleEndianReader r(payload);
  out.request = r.read<std::uint64_t>();
  out.server_ticks = r.read<std::uint64_t>();
  return ParseError::kNone;
}

}  // namespace wingswarm::mocap::natnet
