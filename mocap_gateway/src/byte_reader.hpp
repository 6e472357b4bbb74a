#pragma once
// Bounds-checked reading of little- and big-endian fields from a received packet. Every read
// checks the remaining length first; a failed read leaves the reader in a failed state, so a
// parser can read a whole section and check once. Nothing here ever reads past the buffer.

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <type_traits>
#include <utility>

namespace wingswarm::mocap {

/// Byte order of a wire format.
enum class ByteOrder { kLittle, kBig };

/// A cursor over an immutable byte buffer that never reads past its end.
template <ByteOrder kOrder>
class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> bytes) noexcept : bytes_(bytes) {}

  /// False once any read or skip asked for more bytes than remained.
  bool ok() const noexcept { return ok_; }
  std::size_t offset() const noexcept { return offset_; }
  std::size_t remaining() const noexcept { return bytes_.size() - offset_; }
  /// Marks the reader failed (a parser found a lying field).
  void fail() noexcept { ok_ = false; }

  /// Reads one arithmetic value; 0 and failure if too few bytes remain.
  template <class T>
  T read() noexcept {
    static_assert(std::is_arithmetic_v<T>);
    if (!ok_ || remaining() < sizeof(T)) {
      ok_ = false;
      return T{};
    }
    std::uint8_t raw[sizeof(T)];
    std::memcpy(raw, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    const bool swap = (kOrder == ByteOrder::kLittle) != (std::endian::native == std::endian::little);
    if (swap) {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
    }
    T value;
    std::memcpy(&value, raw, sizeof(T));
    return value;
  }

  /// Skips n bytes; failure if fewer remain.
  void skip(std::size_t n) noexcept {
    if (!ok_ || remaining() < n) {
      ok_ = false;
      return;
    }
    offset_ += n;
  }

  /// Reads a NUL-terminated string of at most max_length characters (NUL consumed, not
  /// returned). Failure if no NUL is found within the buffer or the limit.
  std::string_view read_c_string(std::size_t max_length) noexcept {
    if (!ok_) return {};
    const std::size_t limit = std::min(remaining(), max_length + 1);
    const auto* begin = bytes_.data() + offset_;
    const void* nul = std::memchr(begin, 0, limit);
    if (nul == nullptr) {
      ok_ = false;
      return {};
    }
    const auto length = static_cast<std::size_t>(static_cast<const std::uint8_t*>(nul) - begin);
    offset_ += length + 1;
    return {reinterpret_cast<const char*>(begin), length};  // NOLINT: bytes viewed as chars
  }

  /// A count field that must fit in what remains, given that each item needs at least
  /// min_item_bytes: protects against lying counts before any loop runs. Failure otherwise.
  std::size_t read_count(std::size_t min_item_bytes, std::size_t max_count) noexcept {
    const auto n = read<std::int32_t>();
    if (!ok_ || n < 0 || static_cast<std::size_t>(n) > max_count ||
        static_cast<std::size_t>(n) * min_item_bytes > remaining()) {
      ok_ = false;
      return 0;
    }
    return static_cast<std::size_t>(n);
  }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t offset_ = 0;
  bool ok_ = true;
};

using LittleEndianReader = ByteReader<ByteOrder::kLittle>;
using BigEndianReader = ByteReader<ByteOrder::kBig>;

}  // namespace wingswarm::mocap
