#pragma once
// VRPN TCP stream format (shared/reference/protocols.md), written against the byte layout with
// no VRPN library. A StreamParser is fed the bytes of one TCP connection as they arrive, in
// chunks of any size: it checks the cookie, reassembles messages split across reads, splits
// several messages from one read, keeps the server's sender and type descriptions, and yields
// "vrpn_Tracker Pos_Quat" reports. No sockets, no clock. All fields are big-endian.

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wingswarm::mocap::vrpn {

/// Cookie both sides write first: 16-character magic, two spaces, log-mode digit, NUL padding.
inline constexpr std::size_t kCookieBytes = 24;
/// The part of the cookie that must match (major version).
inline constexpr std::string_view kCookieMagicPrefix = "vrpn: ver. 07.";
/// Message header: u32 length, u32 tv_sec, u32 tv_usec, i32 sender, i32 type, u32 sequence.
inline constexpr std::size_t kHeaderBytes = 24;
/// Largest message we accept [bytes]; VRPN's TCP buffer is 64000 bytes.
inline constexpr std::size_t kMaxMessageBytes = 65536;
/// Payload of a tracker pose: i32 sensor, i32 pad, f64 pos[3], f64 quat[4].
inline constexpr std::size_t kPosQuatPayloadBytes = 64;
/// Type name of a tracker pose report.
inline constexpr std::string_view kPosQuatTypeName = "vrpn_Tracker Pos_Quat";

/// System message types (negative type ids).
inline constexpr std::int32_t kSenderDescription = -1;
inline constexpr std::int32_t kTypeDescription = -2;
inline constexpr std::int32_t kUdpDescription = -3;
inline constexpr std::int32_t kLogDescription = -4;
inline constexpr std::int32_t kDisconnectMessage = -5;

/// The cookie this client writes ("vrpn: ver. 07.35  0", log mode 0).
std::array<std::uint8_t, kCookieBytes> make_cookie() noexcept;
/// True if the peer's cookie starts with kCookieMagicPrefix.
bool cookie_compatible(std::span<const std::uint8_t> cookie) noexcept;

/// Bytes a message with this payload length occupies on the wire (payload padded to 8).
constexpr std::size_t wire_size(std::size_t payload_bytes) noexcept {
  return kHeaderBytes + (payload_bytes + 7U) / 8U * 8U;
}

/// One tracker pose report, in the stream's axes.
struct TrackerPose {
  std::string sender;                  ///< the rigid body's name (device "Plane1@host": "Plane1")
  std::int32_t sensor = 0;
  double time = 0.0;                   ///< header time (server's frame time) [s]
  std::uint32_t sequence = 0;          ///< header sequence number
  std::array<double, 3> position{};    ///< [m]
  std::array<double, 4> quaternion{};  ///< x, y, z, w
};

/// What happened to the bytes fed so far, for logs and the gateway's counters.
struct StreamCounters {
  std::uint64_t messages = 0;           ///< complete messages framed
  std::uint64_t poses = 0;              ///< tracker poses yielded
  std::uint64_t descriptions = 0;       ///< sender and type descriptions accepted
  std::uint64_t bad_descriptions = 0;   ///< descriptions whose lengths do not add up (dropped)
  std::uint64_t bad_pose_lengths = 0;   ///< Pos_Quat messages with payload != 64 (dropped)
  std::uint64_t unknown_senders = 0;    ///< poses from an undescribed sender id (dropped)
  std::uint64_t other_messages = 0;     ///< messages of types we do not use (ignored)
};

/// State of the stream after a feed.
enum class StreamStatus : std::uint8_t {
  kOk = 0,
  kBadCookie,      ///< the peer is not a compatible VRPN server: close the connection
  kBadLength,      ///< a length field is impossible: framing is lost, close the connection
  kDisconnected,   ///< the server sent DISCONNECT
};

/// What a status means, in words for the log.
std::string_view to_string(StreamStatus s) noexcept;

/// Reassembles one TCP connection's byte stream into messages.
class StreamParser {
 public:
  StreamParser() = default;

  /// Feeds received bytes and appends every complete pose report to `poses`. Once the status
  /// is not kOk the parser ignores further bytes (the connection must be closed and a new
  /// parser used for the next one).
  StreamStatus feed(std::span<const std::uint8_t> bytes, std::vector<TrackerPose>& poses);

  StreamStatus status() const noexcept { return status_; }
  bool cookie_received() const noexcept { return cookie_received_; }
  const StreamCounters& counters() const noexcept { return counters_; }
  /// Bytes buffered waiting for the rest of a message.
  std::size_t pending_bytes() const noexcept { return buffer_.size(); }
  /// Name of a server sender id, or "" if not described.
  std::string sender_name(std::int32_t id) const;

 private:
  void handle_message(std::span<const std::uint8_t> message, std::vector<TrackerPose>& poses);
  bool read_description(std::span<const std::uint8_t> payload, std::string& name);

  std::vector<std::uint8_t> buffer_;
  bool cookie_received_ = false;
  StreamStatus status_ = StreamStatus::kOk;
  StreamCounters counters_;
  std::map<std::int32_t, std::string> senders_;
  std::map<std::int32_t, std::string> types_;
};

/// Encodes one message (header + payload padded to 8), e.g. for a test server.
std::vector<std::uint8_t> encode_message(std::int32_t sender, std::int32_t type,
                                         std::uint32_t tv_sec, std::uint32_t tv_usec,
                                         std::uint32_t sequence,
                                         std::span<const std::uint8_t> payload);
/// Encodes a sender (type = kSenderDescription) or type (kTypeDescription) description of `id`.
std::vector<std::uint8_t> encode_description(std::int32_t kind, std::int32_t id,
                                             std::string_view name);
/// Encodes the 64-byte Pos_Quat payload.
std::array<std::uint8_t, kPosQuatPayloadBytes> encode_pos_quat(
    std::int32_t sensor, const std::array<double, 3>& position,
    const std::array<double, 4>& quaternion);

}  // namespace wingswarm::mocap::vrpn
