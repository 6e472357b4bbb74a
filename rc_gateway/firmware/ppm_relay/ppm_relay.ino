// PPM relay for an 8 MHz (3.3 V) Arduino Pro Mini: MSP v2 MSP_SET_RAW_RC frames in on the serial
// port, PPM out on OC1A (D9) into the transmitter's trainer jack, with its own failsafe.
//
//   Timer1, prescaler 8 -> 1 us ticks at 8 MHz, free running (normal mode). Each PPM edge is
//   made by the output-compare hardware at its exact tick (toggle on match, no ISR jitter); the
//   compare ISR only schedules the next edge, at least 300 us away. The overflow ISR extends Timer1 to a 32-bit
//   microsecond clock for the failsafe.
//   USART0 at 250000 baud (U2X, UBRR 3: exact), received by an ISR into a ring buffer; frames
//   are decoded in loop() by the shared code; each valid frame is acknowledged with an empty
//   MSP reply, written without blocking.
//   PPM never stops: before the first frame, when disarmed and in failsafe it carries the
//   failsafe pulses of relay_config.h.
//   D13 LED: off disarmed, on armed, fast blink hold, slow blink failsafe.
//
// The decoder, failsafe state machine and PPM schedule are in src/rc_shared, shared with the
// host build and its tests. Build: see rc_gateway/README.md (arduino-cli or plain avr-gcc).

// The hardware code is in relay_main.cpp (plain C++, no .ino preprocessing needed).

#include "relay_main.h"

void setup() { relay_setup(); }

void loop() { relay_loop(); }
