#include "msp.hpp"

#include <string.h>

#include "crc8_dvb_s2.hpp"

namespace wingswarm {
namespace rc {

namespace {
const uint8_t kPreamble = '$';
const uint8_t kVersion2 = 'X';

bool known_direction(uint8_t c) {
  return c == static_cast<uint8_t>(MspDirection::kRequest) ||
         c == static_cast<uint8_t>(MspDirection::kReply) ||
         c == static_cast<uint8_t>(MspDirection::kError);
}
}  // namespace

size_t msp_encode(MspDirection direction, uint8_t flag, uint16_t command, const uint8_t* payload,
                  uint16_t size, uint8_t* out, size_t capacity) {
  if (size > kMspMaxPayload || capacity < kMspOverhead + size) return 0;
  if (size > 0 && payload == nullptr) return 0;
  out[0] = kPreamble;
  out[1] = kVersion2;
  out[2] = static_cast<uint8_t>(direction);
  out[3] = flag;
  out[4] = static_cast<uint8_t>(command & 0xFFU);
  out[5] = static_cast<uint8_t>(command >> 8);
  out[6] = static_cast<uint8_t>(size & 0xFFU);
  out[7] = static_cast<uint8_t>(size >> 8);
  if (size > 0) memcpy(out + kMspHeaderSize, payload, size);
  out[kMspHeaderSize + size] = crc8_dvb_s2(out + 3, 5U + size);
  return kMspOverhead + size;
}

MspDecoder::MspDecoder(uint16_t max_payload, Filter filter, void* context)
    : max_payload_(max_payload > kMspMaxPayload ? kMspMaxPayload : max_payload),
      filter_(filter),
      context_(context),
      length_(0) {
  memset(buffer_, 0, sizeof(buffer_));
  memset(&stats_, 0, sizeof(stats_));
}

void MspDecoder::push(uint8_t byte) {
  if (length_ == sizeof(buffer_)) {
    // Only reachable when the caller stops polling: a polled buffer never holds more than one
    // incomplete candidate, which is shorter than the buffer.
    drop(1);
    ++stats_.overflows;
  }
  buffer_[length_++] = byte;
}

void MspDecoder::drop(size_t count) {
  if (count >= length_) {
    length_ = 0;
    return;
  }
  memmove(buffer_, buffer_ + count, length_ - count);
  length_ -= count;
}

bool MspDecoder::poll(MspFrame* out) {
  for (;;) {
    size_t skip = 0;
    while (skip < length_ && buffer_[skip] != kPreamble) ++skip;
    if (skip > 0) {
      stats_.garbage_bytes += static_cast<uint32_t>(skip);
      drop(skip);
    }
    if (length_ == 0) return false;
    if ((length_ >= 2 && buffer_[1] != kVersion2) ||
        (length_ >= 3 && !known_direction(buffer_[2]))) {
      ++stats_.bad_headers;
      drop(1);
      continue;
    }
    if (length_ < kMspHeaderSize) return false;
    const uint16_t size = static_cast<uint16_t>(buffer_[6] | (buffer_[7] << 8));
    if (size > max_payload_) {
      ++stats_.oversize;
      drop(1);
      continue;
    }
    const size_t total = kMspOverhead + size;
    if (length_ < total) return false;
    if (crc8_dvb_s2(buffer_ + 3, 5U + size) != buffer_[kMspHeaderSize + size]) {
      ++stats_.crc_errors;
      drop(1);
      continue;
    }
    out->direction = static_cast<MspDirection>(buffer_[2]);
    out->flag = buffer_[3];
    out->command = static_cast<uint16_t>(buffer_[4] | (buffer_[5] << 8));
    out->size = size;
    if (size > 0) memcpy(out->payload, buffer_ + kMspHeaderSize, size);
    if (filter_ != nullptr && !filter_(*out, context_)) {
      ++stats_.rejected;
      drop(1);
      continue;
    }
    ++stats_.frames;
    drop(total);
    return true;
  }
}

}  // namespace rc
}  // namespace wingswarm
