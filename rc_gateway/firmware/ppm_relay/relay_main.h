#ifndef WINGSWARM_PPM_RELAY_MAIN_H
#define WINGSWARM_PPM_RELAY_MAIN_H
// Entry points of the relay (relay_main.cpp), called by the sketch's setup() and loop().

/// Configures Timer1 (PPM, 1 us clock), USART0 and the LED; PPM starts with the failsafe pulses.
void relay_setup();
/// One pass: decode received bytes, run the failsafe, hand channels to the PPM schedule, send
/// acknowledgements. Never blocks.
void relay_loop();

#endif  // WINGSWARM_PPM_RELAY_MAIN_H
