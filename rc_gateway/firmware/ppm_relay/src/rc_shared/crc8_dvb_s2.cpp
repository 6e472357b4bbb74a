#include "crc8_dvb_s2.hpp"

namespace wingswarm {
namespace rc {

uint8_t crc8_dvb_s2_update(uint8_t crc, uint8_t byte) {
  crc = static_cast<uint8_t>(crc ^ byte);
  for (uint8_t bit = 0; bit < 8; ++bit) {
    crc = (crc & 0x80U) != 0 ? static_cast<uint8_t>((crc << 1) ^ 0xD5U)
                             : static_cast<uint8_t>(crc << 1);
  }
  return crc;
}

uint8_t crc8_dvb_s2(const uint8_t* data, size_t size, uint8_t crc) {
  for (size_t i = 0; i < size; ++i) crc = crc8_dvb_s2_update(crc, data[i]);
  return crc;
}

}  // namespace rc
}  // namespace wingswarm
