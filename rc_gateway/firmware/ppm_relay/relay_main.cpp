// The PPM relay's hardware side (see ppm_relay.ino for the overview): Timer1 output compare,
// USART0 interrupt, status LED, and the glue to the shared relay logic in src/rc_shared.
// Plain C++11 without the Arduino core, so that the sketch needs no .ino preprocessing and the
// same file builds with avr-gcc alone.

#include "relay_main.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "relay_config.h"
#include "src/rc_shared/ppm_relay.hpp"
#include "src/rc_shared/relay_loop.hpp"
#include "src/rc_shared/ppm_schedule.hpp"
#include "src/rc_shared/uart_baud.hpp"

#if !defined(F_CPU) || F_CPU != 8000000
#error "ppm_relay is timed for the 8 MHz Pro Mini: Timer1 prescaler 8 must give 1 us ticks"
#endif

static_assert(wingswarm::rc::baud_reachable(F_CPU, relay_config::kBaud),
              "the 8 MHz UART cannot make relay_config::kBaud within 2 %");
static_assert(relay_config::kChannelCount >= 1 && relay_config::kChannelCount <= 8,
              "1 to 8 channels");
static_assert(relay_config::kArmChannel < relay_config::kChannelCount,
              "arm channel outside the frame");

namespace {

wingswarm::rc::RelaySettings make_settings() {
  wingswarm::rc::RelaySettings s;
  s.rules.channel_count = relay_config::kChannelCount;
  s.rules.arm_channel = relay_config::kArmChannel;
  for (uint8_t i = 0; i < wingswarm::rc::kMaxChannels; ++i) {
    s.failsafe_pulses[i] = relay_config::kFailsafePulses[i];
    s.safe_min[i] = relay_config::kSafeMin[i];
    s.safe_max[i] = relay_config::kSafeMax[i];
  }
  s.policy.hold_after_us = relay_config::kHoldAfterUs;
  s.policy.failsafe_after_us = relay_config::kFailsafeAfterUs;
  s.policy.arm_frames = relay_config::kArmFrames;
  return s;
}

wingswarm::rc::PpmRelay g_relay(make_settings());
wingswarm::rc::PpmSchedule g_schedule(relay_config::kFailsafePulses, relay_config::kChannelCount);
bool g_settings_ok = false;

}  // namespace

volatile RelayDiagnostics relay_diagnostics;

namespace {

// ---- 32-bit microsecond clock from Timer1 --------------------------------------------------
volatile uint16_t g_timer1_overflows = 0;

}  // namespace

ISR(TIMER1_OVF_vect) { ++g_timer1_overflows; }

namespace {

uint32_t micros32() {
  uint16_t high;
  uint16_t low;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    high = g_timer1_overflows;
    low = TCNT1;
    // An overflow that happened after interrupts were disabled is not counted yet.
    if ((TIFR1 & _BV(TOV1)) != 0 && low < 0x8000U) ++high;
  }
  return (static_cast<uint32_t>(high) << 16) | low;
}

// ---- PPM by output compare ----------------------------------------------------------------
// Both compare units toggle their pin at every match (COM1x1:0 = 0b01): the schedule's levels
// strictly alternate, so the ISR only moves the compare point; it never writes TCCR1A.
const uint8_t kToggleA = _BV(COM1A0);
const uint8_t kToggleB = relay_config::kInvertedCopyOnOc1b ? _BV(COM1B0) : 0;
// Idle level (between separators) of OC1A, and of OC1B which carries the inverse.
const bool kIdleHighA = !relay_config::kSeparatorHigh;
const uint16_t kLevelSetTicks = 16;     // the match that sets the idle levels [us after start]
const uint16_t kFirstEdgeTicks = 1000;  // first separator [us after start]

}  // namespace

// The hardware has just toggled the pins into the segment that starts now. Interruptible (the
// next match is >= 300 us away), so that the UART's interrupts need not wait the 20-30 us this
// takes; none of the handlers that may nest here touches a 16-bit Timer1 register, whose writes
// share one TEMP byte with every other such access.
ISR(TIMER1_COMPA_vect, ISR_NOBLOCK) {
  const wingswarm::rc::PpmSegment segment = g_schedule.next();
  OCR1A += segment.duration_us;
  OCR1B = OCR1A;
}

namespace {

// Each compare unit's output latch is 0 after any reset (datasheet: "If a system reset occur,
// the OC1x Register is reset to 0"). The outputs that must idle high toggle once, at a real
// compare match, while their pins are still inputs; then the pins become outputs at their idle
// levels. No forced compare (FOC1x) and no PORTB bit of PB1/PB2 is needed: PORTB1/2 stay 0.
void start_ppm() {
  TIMSK1 = 0;
  TCCR1B = 0;  // stop Timer1 (the Arduino core set it up for analogWrite)
  TCCR1A = static_cast<uint8_t>((kIdleHighA ? kToggleA : 0) | (kIdleHighA ? 0 : kToggleB));
  TCNT1 = 0;
  OCR1A = kLevelSetTicks;
  OCR1B = kLevelSetTicks;
  TIFR1 = _BV(OCF1A) | _BV(OCF1B) | _BV(TOV1);
  TCCR1B = _BV(CS11);  // normal mode, prescaler 8: 1 us per tick at 8 MHz
  while ((TIFR1 & _BV(OCF1A)) == 0) {
  }
  TCCR1A = static_cast<uint8_t>(kToggleA | kToggleB);
  DDRB |= _BV(DDB1);                                         // OC1A = D9
  if (relay_config::kInvertedCopyOnOc1b) DDRB |= _BV(DDB2);  // OC1B = D10
  OCR1A = kLevelSetTicks + kFirstEdgeTicks;
  OCR1B = OCR1A;
  TIFR1 = _BV(OCF1A) | _BV(OCF1B);
  TIMSK1 = _BV(OCIE1A) | _BV(TOIE1);
}

// ---- USART0 -------------------------------------------------------------------------------
const uint8_t kRxSize = 64;  // 2.5 ms of bytes at 250000 baud; a power of two
volatile uint8_t g_rx[kRxSize];
volatile uint8_t g_rx_head = 0;
volatile uint8_t g_rx_tail = 0;
// Replies, sent at line rate by the data-register-empty interrupt.
const uint8_t kTxSize = 16;  // a power of two, above one reply (10 bytes)
volatile uint8_t g_tx[kTxSize];
volatile uint8_t g_tx_head = 0;
volatile uint8_t g_tx_tail = 0;

}  // namespace

ISR(USART_UDRE_vect) {
  const uint8_t tail = g_tx_tail;
  if (tail == g_tx_head) {
    UCSR0B &= static_cast<uint8_t>(~_BV(UDRIE0));  // queue empty: until the next reply
    return;
  }
  UDR0 = g_tx[tail];
  g_tx_tail = static_cast<uint8_t>((tail + 1U) & (kTxSize - 1U));
}

ISR(USART_RX_vect) {
  const uint8_t status = UCSR0A;
  const uint8_t byte = UDR0;
  if ((status & (_BV(FE0) | _BV(DOR0))) != 0) ++relay_diagnostics.rx_line_errors;
  if ((status & _BV(FE0)) != 0) return;  // a byte with a framing error is not data
  const uint8_t next = static_cast<uint8_t>((g_rx_head + 1U) & (kRxSize - 1U));
  if (next == g_rx_tail) {
    ++relay_diagnostics.rx_overflows;
    return;
  }
  g_rx[g_rx_head] = byte;
  g_rx_head = next;
}

namespace {

bool rx_pop(uint8_t* byte) {
  const uint8_t tail = g_rx_tail;
  if (tail == g_rx_head) return false;  // one-byte reads and writes: no lock needed
  *byte = g_rx[tail];
  g_rx_tail = static_cast<uint8_t>((tail + 1U) & (kRxSize - 1U));
  return true;
}

// The relay loop's port on this chip (rc_shared/relay_loop.hpp).
struct AvrPort {
  uint32_t micros() { return micros32(); }
  bool rx_pop(uint8_t* byte) { return ::rx_pop(byte); }
  bool tx_push(uint8_t byte) {
    const uint8_t head = g_tx_head;
    const uint8_t next = static_cast<uint8_t>((head + 1U) & (kTxSize - 1U));
    if (next == g_tx_tail) return false;  // full: the reply waits in the relay's queue
    g_tx[head] = byte;
    g_tx_head = next;
    return true;  // sent once the pass has queued the whole reply: start_tx()
  }
  void set_channels(const uint16_t* channels, uint8_t /*count*/) {
    // Taken by the compare ISR at the next frame start, never in the middle of a frame.
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { g_schedule.set_channels(channels); }
  }
};

// The data-register-empty interrupt sends the queue at line rate. Started after a pass has
// queued all its bytes, so that a reply leaves back to back, not at the pace of the loop.
void start_tx() {
  if (g_tx_head != g_tx_tail) UCSR0B |= _BV(UDRIE0);
}

void start_uart() {
  const uint16_t ubrr = static_cast<uint16_t>(wingswarm::rc::ubrr_u2x(F_CPU, relay_config::kBaud));
  // Configured with interrupts off and enabled by the last write. The transmitter is never
  // disabled afterwards: replies start and stop through UDRIE0 alone.
  UCSR0A = _BV(U2X0);
  UBRR0H = static_cast<uint8_t>(ubrr >> 8);
  UBRR0L = static_cast<uint8_t>(ubrr & 0xFFU);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

// ---- status LED on D13 (PB5) --------------------------------------------------------------
void show_state(uint32_t now_us) {
  bool on = false;
  switch (g_relay.state()) {
    case wingswarm::rc::LinkState::kDisarmed:
      on = false;
      break;
    case wingswarm::rc::LinkState::kArmed:
      on = true;
      break;
    case wingswarm::rc::LinkState::kHold:
      on = ((now_us >> 16) & 1U) != 0;
      break;  // ~7.6 Hz
    case wingswarm::rc::LinkState::kFailsafe:
      on = ((now_us >> 19) & 1U) != 0;
      break;  // ~1 Hz
  }
  if (!g_settings_ok) on = ((now_us >> 17) & 1U) != 0;  // bad relay_config.h: steady fast blink
  // Single-bit writes (sbi/cbi): nothing else of PORTB is ever written, PB1/PB2's bits included.
  if (on) {
    PORTB |= _BV(PORTB5);
  } else {
    PORTB &= static_cast<uint8_t>(~_BV(PORTB5));
  }
}

}  // namespace

void relay_setup() {
  cli();
  g_settings_ok = wingswarm::rc::relay_settings_valid(make_settings());
  DDRB |= _BV(DDB5);
  start_ppm();
  start_uart();
  if (relay_config::kUseWatchdog) wdt_enable(WDTO_250MS);
  sei();
}

void relay_loop() {
  static AvrPort port;
  // A bounded number of bytes per pass, the clock read again for each: the failsafe's time
  // advances under any input (rc_shared/relay_loop.hpp).
  wingswarm::rc::relay_pass(g_relay, port, g_settings_ok);
  start_tx();
  relay_diagnostics.link_state = static_cast<uint8_t>(g_relay.state());
  show_state(micros32());
  if (relay_config::kUseWatchdog) wdt_reset();
}

#ifndef ARDUINO
// Built with plain avr-gcc (no Arduino core): the same entry points.
int main() {
  relay_setup();
  for (;;) relay_loop();
}
#endif
