#ifndef WINGSWARM_RC_SHARED_RELAY_LOOP_HPP
#define WINGSWARM_RC_SHARED_RELAY_LOOP_HPP
// One pass of the relay's main loop, over its hardware given as a port, so that the host tests
// run the very loop the chip runs against a simulated UART and clock. Plain C++11.
//
// The failsafe's clock must advance however much input arrives: decoding a byte costs the 8 MHz
// chip up to about 100 us against 40 us per byte on a 250000 baud line, so a loop that drains the
// receive ring before letting time pass would never let it pass under a stream of garbage (the
// plane would stay armed on its last channels). A pass decodes at most kMaxBytesPerPass bytes,
// each stamped with the clock read for it, then lets time pass for the failsafe; bytes that
// arrive faster than the chip decodes them overflow the receive ring and are counted there.

#include <stdint.h>

#include "ppm_relay.hpp"

namespace wingswarm {
namespace rc {

/// Bytes decoded per pass at most (a pass then stays under a millisecond on the chip).
const uint8_t kMaxBytesPerPass = 8;

/// The port: uint32_t micros(); bool rx_pop(uint8_t*); bool tx_push(uint8_t) (false: full);
/// void set_channels(const uint16_t*, uint8_t count) (taken at the next PPM frame).
/// `accept_input`: false drops every byte (the chip's settings are invalid).
template <class Port>
void relay_pass(PpmRelay& relay, Port& port, bool accept_input) {
  uint8_t byte;
  for (uint8_t n = 0; n < kMaxBytesPerPass && port.rx_pop(&byte); ++n) {
    if (accept_input) relay.receive(byte, port.micros());
  }
  relay.update(port.micros());
  port.set_channels(relay.channels(), relay.count());
  // Replies go to the port's transmit queue, which sends them at line rate.
  while (relay.tx_pending() > 0) {
    if (!relay.peek_tx_byte(&byte) || !port.tx_push(byte)) break;
    relay.take_tx_byte(&byte);
  }
}

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_RELAY_LOOP_HPP
