#pragma once
// OptiTrack NatNet wire format (shared/reference/protocols.md), written against the byte layout
// with no vendor SDK. Pure functions over byte buffers: no sockets, no clock. Every field is
// bounds-checked; a packet whose lengths or counts do not add up is rejected with a reason.
// All multi-byte fields are little-endian. Positions are in the stream's own axes (Motive:
// Y up by default) [m]; see axis_conversion.hpp for the conversion to the world frame W.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wingswarm::mocap::natnet {

/// Message ids (u16 at the start of every packet).
enum class MessageId : std::uint16_t {
  kConnect = 0,
  kServerInfo = 1,
  kRequest = 2,
  kResponse = 3,
  kRequestModelDef = 4,
  kModelDef = 5,
  kRequestFrameOfData = 6,
  kFrameOfData = 7,
  kMessageString = 8,
  kDisconnect = 9,
  kKeepAlive = 10,
  kDisconnectByTimeout = 11,
  kEchoRequest = 12,
  kEchoResponse = 13,
  kDiscovery = 14,
  kUnrecognizedRequest = 100,
};

/// Why a packet was rejected.
enum class ParseError : std::uint8_t {
  kNone = 0,
  kTruncated,        ///< shorter than its header or a field needs
  kLengthMismatch,   ///< payload byte count disagrees with the datagram size
  kBadCount,         ///< a count is negative, absurd, or larger than the bytes left can hold
  kBadString,        ///< a C string without its NUL within the packet or its limit
  kSectionSize,      ///< a 4.1+ section byte count disagrees with its content
  kTrailingBytes,    ///< bytes left over after the last field
  kBadEndTag,        ///< the frame's end-of-data tag is not 0
  kUnsupportedVersion,  ///< NatNet older than 3.0
};

/// Human-readable name of a parse error (for logs and counters).
std::string_view to_string(ParseError e) noexcept;

/// Largest NatNet datagram we accept [bytes] (the SDK's MAX_PACKETSIZE is 65503).
inline constexpr std::size_t kMaxPacketBytes = 65507;
/// Packet header: u16 message id, u16 payload byte count.
inline constexpr std::size_t kHeaderBytes = 4;
/// One rigid body in a frame: i32 id, f32 x3 position, f32 x4 quaternion, f32 error, i16 params.
inline constexpr std::size_t kRigidBodyBytes = 38;
/// One labeled marker (3.0+): i32 id, f32 x3, f32 size, i16 params, f32 residual.
inline constexpr std::size_t kLabeledMarkerBytes = 26;
/// Bit of a rigid body's params: the body was tracked in this frame.
inline constexpr std::int16_t kRigidBodyTrackingValid = 0x01;

/// A NatNet protocol version (major, minor, build, revision).
struct Version {
  std::uint8_t major = 0;
  std::uint8_t minor = 0;
  std::uint8_t build = 0;
  std::uint8_t revision = 0;
  bool at_least(int maj, int min) const noexcept {
    return major > maj || (major == maj && minor >= min);
  }
  /// 4.1 and later: section byte counts, assets and precision timestamps.
  bool has_section_sizes() const noexcept { return at_least(4, 1); }
  friend bool operator==(const Version&, const Version&) = default;
};

/// A packet split into its header fields and payload (a view into the datagram).
struct Packet {
  std::uint16_t id = 0;
  std::span<const std::uint8_t> payload;
};

/// Splits a datagram into id and payload. The payload byte count must match the datagram.
ParseError split_packet(std::span<const std::uint8_t> datagram, Packet& out) noexcept;

/// SERVERINFO payload (279 bytes).
struct ServerInfo {
  std::string application_name;
  Version application_version;
  Version natnet_version;
  std::uint64_t clock_frequency = 0;  ///< server clock [ticks/s] for the latency fields
  std::uint16_t data_port = 0;        ///< UDP port the server streams frames to
  bool multicast = false;
  std::array<std::uint8_t, 4> multicast_group{};  ///< a.b.c.d
};
inline constexpr std::size_t kServerInfoBytes = 279;
ParseError parse_server_info(std::span<const std::uint8_t> payload, ServerInfo& out);

/// One rigid body of a frame, in the stream's axes.
struct RigidBodyPose {
  std::int32_t id = 0;
  std::array<float, 3> position{};    ///< [m]
  std::array<float, 4> quaternion{};  ///< x, y, z, w (rigid body in stream axes)
  float mean_error = 0.0F;            ///< mean marker error [m]
  std::int16_t params = 0;            ///< bit 0x01: tracking valid
  bool tracking_valid() const noexcept { return (params & kRigidBodyTrackingValid) != 0; }
};

/// A FRAMEOFDATA payload. Only rigid bodies are kept; other sections are checked and counted.
struct FrameOfData {
  std::int32_t frame_number = 0;
  std::size_t marker_set_count = 0;
  std::size_t unlabeled_marker_count = 0;
  std::vector<RigidBodyPose> rigid_bodies;  ///< top-level rigid bodies
  std::size_t skeleton_count = 0;
  std::size_t asset_count = 0;  ///< 4.1+
  std::size_t labeled_marker_count = 0;
  std::size_t force_plate_count = 0;
  std::size_t device_count = 0;
  std::uint32_t timecode = 0;
  std::uint32_t timecode_sub = 0;
  double timestamp = 0.0;                  ///< [s] since Motive started
  std::uint64_t camera_mid_exposure = 0;   ///< server clock ticks
  std::uint64_t camera_data_received = 0;  ///< server clock ticks
  std::uint64_t transmit = 0;              ///< server clock ticks
  std::uint32_t precision_seconds = 0;     ///< 4.1+
  std::uint32_t precision_fraction = 0;    ///< 4.1+
  std::int16_t frame_params = 0;
};
/// Parses a FRAMEOFDATA payload laid out for `version` (3.0 and later). Every byte must be
/// consumed; `out` is unspecified on error.
ParseError parse_frame_of_data(std::span<const std::uint8_t> payload, const Version& version,
                               FrameOfData& out);

/// A rigid-body model definition (from MODELDEF): the name for an id.
struct RigidBodyDescription {
  std::string name;
  std::int32_t id = 0;
  std::int32_t parent_id = -1;
  std::array<float, 3> offset{};  ///< [m]
};
/// The rigid bodies of a MODELDEF payload.
struct ModelDefinitions {
  std::vector<RigidBodyDescription> rigid_bodies;
  /// False if parsing stopped at a dataset type whose pre-4.1 layout is not supported (force
  /// plates, devices, cameras): rigid bodies before it are still valid.
  bool complete = true;
};
ParseError parse_model_definitions(std::span<const std::uint8_t> payload, const Version& version,
                                   ModelDefinitions& out);

/// A bare request packet (KEEPALIVE, REQUEST_MODELDEF...): header with no payload.
std::array<std::uint8_t, kHeaderBytes> encode_request(MessageId id) noexcept;

/// What a client says about itself in CONNECT and DISCOVERY, as the SDK's NatNetLib does: a
/// server may pick the frame layout it streams to this client by `natnet_version`.
struct ClientHello {
  std::string application_name = "NatNetLib";  ///< at most 255 characters
  Version application_version{3, 0, 0, 0};
  Version natnet_version{3, 0, 0, 0};
};
/// CONNECT / DISCOVERY payload: name zero-padded to 256 bytes, then the two versions.
inline constexpr std::size_t kClientHelloBytes = 264;
/// A CONNECT (or, with MessageId::kDiscovery, a DISCOVERY broadcast) packet, header included.
/// A name longer than 255 characters is cut.
std::vector<std::uint8_t> encode_client_hello(MessageId id, const ClientHello& hello);
/// Reads a CONNECT / DISCOVERY payload (what a server checks).
ParseError parse_client_hello(std::span<const std::uint8_t> payload, ClientHello& out);

/// ECHOREQUEST payload: a u64 the server sends back (the SDK sends its own clock).
inline constexpr std::size_t kEchoRequestBytes = 8;
/// ECHORESPONSE payload: the request's u64, then the server clock [ticks] when it received it.
inline constexpr std::size_t kEchoResponseBytes = 16;
struct EchoResponse {
  std::uint64_t request = 0;       ///< the value of the ECHOREQUEST answered
  std::uint64_t server_ticks = 0;  ///< server clock at its receipt [ticks, clock_frequency]
};
std::array<std::uint8_t, kHeaderBytes + kEchoRequestBytes> encode_echo_request(
    std::uint64_t value) noexcept;
ParseError parse_echo_response(std::span<const std::uint8_t> payload, EchoResponse& out) noexcept;

}  // namespace wingswarm::mocap::natnet
