#ifndef WINGSWARM_RC_SHARED_UART_BAUD_HPP
#define WINGSWARM_RC_SHARED_UART_BAUD_HPP
// Which serial rates an AVR UART in double-speed mode (U2X, divisor 8) can produce. The firmware
// checks its rate at compile time; the gateway refuses rates the relay cannot receive.

#include <stdint.h>

namespace wingswarm {
namespace rc {

const uint32_t kRelayCpuHz = 8000000UL;     ///< 8 MHz Pro Mini (3.3 V) [Hz]
const uint32_t kMaxBaudErrorPermille = 20;  ///< 2 %: beyond this bytes garble

/// UBRR register value for `baud` in U2X mode, rounded to the nearest divisor.
constexpr uint32_t ubrr_u2x(uint32_t cpu_hz, uint32_t baud) {
  return (cpu_hz + 4UL * baud) / (8UL * baud) - 1UL;
}
/// The rate that UBRR value really gives [baud].
constexpr uint32_t actual_baud_u2x(uint32_t cpu_hz, uint32_t ubrr) {
  return cpu_hz / (8UL * (ubrr + 1UL));
}
/// |actual - wanted| / wanted [1/1000]; only meaningful for 8 * baud <= cpu_hz.
constexpr uint32_t baud_error_permille(uint32_t cpu_hz, uint32_t baud) {
  return (actual_baud_u2x(cpu_hz, ubrr_u2x(cpu_hz, baud)) > baud
              ? actual_baud_u2x(cpu_hz, ubrr_u2x(cpu_hz, baud)) - baud
              : baud - actual_baud_u2x(cpu_hz, ubrr_u2x(cpu_hz, baud))) *
         1000UL / baud;
}
/// True if the UART reaches `baud` within kMaxBaudErrorPermille.
constexpr bool baud_reachable(uint32_t cpu_hz, uint32_t baud) {
  return baud > 0 && 8UL * baud <= cpu_hz &&
         baud_error_permille(cpu_hz, baud) <= kMaxBaudErrorPermille;
}

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_UART_BAUD_HPP
