#include "vrpn_protocol.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include "byte_reader.hpp"

namespace wingswarm::mocap::vrpn {

namespace {

// Longest sender or type name accepted [characters].
constexpr std::size_t kMaxNameLength = 1024;

// Appends a big-endian field (a resize and a byte loop: no insert of a stack array, which GCC 12
// misreports as an overflow under -O2).
template <class T>
void put_be(std::vector<std::uint8_t>& out, T value) {
  std::uint8_t raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  const std::size_t at = out.size();
  out.resize(at + sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    out[at + i] = std::endian::native == std::endian::little ? raw[sizeof(T) - 1 - i] : raw[i];
  }
}

}  // namespace

std::array<std::uint8_t, kCookieBytes> make_cookie() noexcept {
  static constexpr std::string_view kText = "vrpn: ver. 07.35  0";
  std::array<std::uint8_t, kCookieBytes> cookie{};
  std::copy(kText.begin(), kText.end(), cookie.begin());
  return cookie;
}

bool cookie_compatible(std::span<const std::uint8_t> cookie) noexcept {
  if (cookie.size() < kCookieMagicPrefix.size()) return false;
  return std::equal(kCookieMagicPrefix.begin(), kCookieMagicPrefix.end(), cookie.begin(),
                    [](char a, std::uint8_t b) { return static_cast<std::uint8_t>(a) == b; });
}

std::string StreamParser::sender_name(std::int32_t id) const {
  const auto it = senders_.find(id);
  return it == senders_.end() ? std::string() : it->second;
}

StreamStatus StreamParser::feed(std::span<const std::uint8_t> bytes,
                                std::vector<TrackerPose>& poses) {
  if (status_ != StreamStatus::kOk) return status_;
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
  std::size_t used = 0;
  const std::span<const std::uint8_t> all(buffer_);
  if (!cookie_received_) {
    if (all.size() < kCookieBytes) return status_;
    if (!cookie_compatible(all.first(kCookieBytes))) {
      status_ = StreamStatus::kBadCookie;
      buffer_.clear();
      return status_;
    }
    cookie_received_ = true;
    used = kCookieBytes;
  }
  while (status_ == StreamStatus::kOk && all.size() - used >= kHeaderBytes) {
    BigEndianReader header(all.subspan(used, kHeaderBytes));
    const auto length = header.read<std::uint32_t>();
    // The length counts the header and the unpadded payload: it cannot be shorter than the
    // header, and nothing sane is longer than VRPN's own buffer. Either way framing is lost.
    if (length < kHeaderBytes || length > kMaxMessageBytes) {
      status_ = StreamStatus::kBadLength;
      break;
    }
    const std::size_t on_wire = wire_size(length - kHeaderBytes);
    if (all.size() - used < on_wire) break;  // the rest arrives in a later read
    ++counters_.messages;
    handle_message(all.subspan(used, length), poses);
    used += on_wire;
  }
  if (status_ != StreamStatus::kOk) {
    buffer_.clear();
  } else {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(used));
  }
  return status_;
}

bool StreamParser::read_description(std::span<const std::uint8_t> payload, std::string& name) {
  BigEndianReader r(payload);
  const auto length = r.read<std::uint32_t>();
  // The length includes the name's NUL, and must fit in the payload.
  if (!r.ok() || length == 0 || length > kMaxNameLength || length > r.remaining()) return false;
  const auto* chars = reinterpret_cast<const char*>(payload.data() + 4);  // NOLINT: bytes as chars
  const std::size_t n = std::find(chars, chars + length, '\0') - chars;
  if (n == 0) return false;
  name.assign(chars, n);
  return true;
}

void StreamParser::handle_message(std::span<const std::uint8_t> message,
                                  std::vector<TrackerPose>& poses) {
  BigEndianReader r(message);
  r.skip(4);  // length, already checked
  const auto tv_sec = r.read<std::uint32_t>();
  const auto tv_usec = r.read<std::uint32_t>();
  const auto sender = r.read<std::int32_t>();
  const auto type = r.read<std::int32_t>();
  const auto sequence = r.read<std::uint32_t>();
  const auto payload = message.subspan(kHeaderBytes);

  if (type == kSenderDescription || type == kTypeDescription) {
    std::string name;
    if (!read_description(payload, name)) {
      ++counters_.bad_descriptions;
      return;
    }
    if (type == kSenderDescription) {
      senders_[sender] = std::move(name);
    } else {
      types_[sender] = std::move(name);
    }
    ++counters_.descriptions;
    return;
  }
  if (type == kDisconnectMessage) {
    status_ = StreamStatus::kDisconnected;
    return;
  }
  const auto type_it = types_.find(type);
  if (type < 0 || type_it == types_.end() || type_it->second != kPosQuatTypeName) {
    ++counters_.other_messages;
    return;
  }
  if (payload.size() != kPosQuatPayloadBytes) {
    ++counters_.bad_pose_lengths;
    return;
  }
  const auto sender_it = senders_.find(sender);
  if (sender_it == senders_.end()) {
    ++counters_.unknown_senders;
    return;
  }
  BigEndianReader p(payload);
  TrackerPose pose;
  pose.sender = sender_it->second;
  pose.sensor = p.read<std::int32_t>();
  p.skip(4);
  for (auto& x : pose.position) x = p.read<double>();
  for (auto& x : pose.quaternion) x = p.read<double>();
  pose.time = static_cast<double>(tv_sec) + 1e-6 * static_cast<double>(tv_usec);
  pose.sequence = sequence;
  if (!p.ok()) return;  // cannot happen: the payload length was checked
  ++counters_.poses;
  poses.push_back(std::move(pose));
}

std::vector<std::uint8_t> encode_message(std::int32_t sender, std::int32_t type,
                                         std::uint32_t tv_sec, std::uint32_t tv_usec,
                                         std::uint32_t sequence,
                                         std::span<const std::uint8_t> payload) {
  std::vector<std::uint8_t> out;
  out.reserve(wire_size(payload.size()));
  put_be(out, static_cast<std::uint32_t>(kHeaderBytes + payload.size()));
  put_be(out, tv_sec);
  put_be(out, tv_usec);
  put_be(out, sender);
  put_be(out, type);
  put_be(out, sequence);
  out.insert(out.end(), payload.begin(), payload.end());
  out.resize(wire_size(payload.size()), 0);
  return out;
}

std::vector<std::uint8_t> encode_description(std::int32_t kind, std::int32_t id,
                                             std::string_view name) {
  std::vector<std::uint8_t> payload;
  put_be(payload, static_cast<std::uint32_t>(name.size() + 1));
  payload.insert(payload.end(), name.begin(), name.end());
  payload.push_back(0);
  return encode_message(id, kind, 0, 0, 0, payload);
}

std::array<std::uint8_t, kPosQuatPayloadBytes> encode_pos_quat(
    std::int32_t sensor, const std::array<double, 3>& position,
    const std::array<double, 4>& quaternion) {
  std::vector<std::uint8_t> v;
  put_be(v, sensor);
  put_be(v, std::int32_t{0});
  for (double x : position) put_be(v, x);
  for (double x : quaternion) put_be(v, x);
  std::array<std::uint8_t, kPosQuatPayloadBytes> out{};
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

std::string_view to_string(StreamStatus s) noexcept {
  switch (s) {
    case StreamStatus::kOk: return "ok";
    case StreamStatus::kBadCookie:
      return "bad cookie (the peer is no VRPN server, or speaks another major version)";
    case StreamStatus::kBadLength: return "bad framing (a message length no stream can carry)";
    case StreamStatus::kDisconnected: return "the server sent DISCONNECT";
  }
  return "unknown";
}

}  // namespace wingswarm::mocap::vrpn
