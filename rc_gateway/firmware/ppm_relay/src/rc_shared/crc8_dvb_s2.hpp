#ifndef WINGSWARM_RC_SHARED_CRC8_DVB_S2_HPP
#define WINGSWARM_RC_SHARED_CRC8_DVB_S2_HPP
// CRC-8/DVB-S2 (polynomial 0xD5, init 0, no reflection, no final xor), the checksum of MSP v2.
// Shared by the host gateway and the relay firmware: plain C++11, no allocation, no exceptions.

#include <stddef.h>
#include <stdint.h>

namespace wingswarm {
namespace rc {

/// The CRC after feeding one more byte.
uint8_t crc8_dvb_s2_update(uint8_t crc, uint8_t byte);

/// The CRC of `size` bytes, starting from `crc` (0 for a fresh checksum).
uint8_t crc8_dvb_s2(const uint8_t* data, size_t size, uint8_t crc = 0);

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_CRC8_DVB_S2_HPP
