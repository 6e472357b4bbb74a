#ifndef WINGSWARM_RC_SHARED_MSP_HPP
#define WINGSWARM_RC_SHARED_MSP_HPP
// MSP v2 framing: '$' 'X' direction, u8 flag, u16 command (LE), u16 size (LE), payload, u8 CRC-8/
// DVB-S2 over flag..payload. Encoder and a resynchronising, allocation-free decoder, shared by
// the host gateway and the relay firmware (plain C++11: it also builds with avr-gcc).

#include <stddef.h>
#include <stdint.h>

namespace wingswarm {
namespace rc {

/// Third byte of a frame: who sends it.
enum class MspDirection : uint8_t {
  kRequest = '<',  ///< host to device
  kReply = '>',    ///< device to host
  kError = '!',    ///< device to host: the request failed
};

const uint16_t kMspSetRawRc = 200;   ///< payload: n x u16 LE channel pulse widths [us]
const uint16_t kMspMaxPayload = 64;  ///< largest payload either side ever accepts [bytes]
const size_t kMspHeaderSize = 8;     ///< '$' 'X' dir flag cmd(2) size(2)
const size_t kMspOverhead = 9;       ///< header + CRC [bytes]
const size_t kMspMaxFrameSize = kMspOverhead + kMspMaxPayload;

/// One decoded frame (the payload is copied: the frame stays valid after the decoder moves on).
struct MspFrame {
  MspDirection direction;
  uint8_t flag;
  uint16_t command;
  uint16_t size;  ///< payload bytes used
  uint8_t payload[kMspMaxPayload];
};

/// Writes one frame into `out`. Returns the frame's length in bytes, or 0 (nothing written) if
/// `size` > kMspMaxPayload or the frame does not fit in `capacity`.
size_t msp_encode(MspDirection direction, uint8_t flag, uint16_t command, const uint8_t* payload,
                  uint16_t size, uint8_t* out, size_t capacity);

/// What the decoder dropped, by reason. Counters wrap at 2^32.
struct MspDecoderStats {
  uint32_t frames;         ///< frames returned by poll()
  uint32_t garbage_bytes;  ///< bytes that could not start a frame
  uint32_t bad_headers;    ///< '$' not followed by 'X' and a known direction
  uint32_t oversize;       ///< size field above the decoder's limit
  uint32_t crc_errors;     ///< complete candidates with a wrong CRC
  uint32_t rejected;       ///< CRC-valid candidates the filter refused
  uint32_t overflows;      ///< bytes lost because push() was called on a full buffer
};

/// Byte-stream decoder. push() bytes as they arrive, then call poll() until it returns false.
/// A candidate that turns out bad (header, size, CRC, filter) costs only its leading '$': the
/// bytes after it are scanned again, so a real frame hidden behind garbage or inside a truncated
/// frame is still found.
class MspDecoder {
 public:
  /// A semantic check run on each CRC-valid candidate; false treats it like a CRC error.
  typedef bool (*Filter)(const MspFrame& frame, void* context);

  /// @param max_payload strict size limit [bytes], at most kMspMaxPayload (larger is clamped).
  explicit MspDecoder(uint16_t max_payload = kMspMaxPayload, Filter filter = nullptr,
                      void* context = nullptr);

  /// Appends one received byte (on a full buffer the oldest byte is dropped and counted).
  void push(uint8_t byte);
  /// The next complete, CRC-valid, accepted frame, if any; false when more bytes are needed.
  bool poll(MspFrame* out);
  /// Forgets buffered bytes (counters are kept).
  void reset() { length_ = 0; }

  const MspDecoderStats& stats() const { return stats_; }
  size_t buffered() const { return length_; }
  uint16_t max_payload() const { return max_payload_; }

 private:
  void drop(size_t count);

  uint16_t max_payload_;
  Filter filter_;
  void* context_;
  size_t length_;
  uint8_t buffer_[kMspMaxFrameSize];
  MspDecoderStats stats_;
};

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_MSP_HPP
