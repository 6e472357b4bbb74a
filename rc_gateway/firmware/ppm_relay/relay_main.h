#ifndef WINGSWARM_PPM_RELAY_MAIN_H
#define WINGSWARM_PPM_RELAY_MAIN_H
// Entry points of the relay (relay_main.cpp), called by the sketch's setup() and loop().

#include <stdint.h>

/// Configures Timer1 (PPM, 1 us clock), USART0 and the LED; PPM starts with the failsafe pulses.
void relay_setup();
/// One pass: decode received bytes, run the failsafe, hand channels to the PPM schedule, send
/// acknowledgements. Never blocks.
void relay_loop();

/// What the relay shows a debugger or the emulator test (rc_gateway/tests/emulated_relay.cpp),
/// which reads it from RAM by its symbol: byte 0 link state, bytes 1-2 and 3-4 the counters (LE).
struct RelayDiagnostics {
  uint8_t link_state;       ///< wingswarm::rc::LinkState's value, updated every pass
  uint16_t rx_overflows;    ///< bytes dropped because the receive ring was full (wraps)
  uint16_t rx_line_errors;  ///< framing errors and hardware overruns (wraps)
};
extern "C" volatile RelayDiagnostics relay_diagnostics;

#endif  // WINGSWARM_PPM_RELAY_MAIN_H
