#ifndef WINGSWARM_PPM_RELAY_CONFIG_H
#define WINGSWARM_PPM_RELAY_CONFIG_H
// Build-time settings of the PPM relay. They must match the gateway's calibration file:
// `rc_calibrate show --calibration <file>` prints the channel count, arm channel and failsafe
// pulses to copy here.

#include <stdint.h>

namespace relay_config {

const uint32_t kBaud =
    250000;  ///< serial rate; must be exact on 8 MHz (250000, 100000, 76800, 38400)
const uint8_t kChannelCount = 5;  ///< channels per MSP frame and per PPM frame (1..8)
const uint8_t kArmChannel = 4;    ///< index of the arm channel (0-based)

/// Output when disarmed or in failsafe [us]: throttle off, surfaces neutral or glide trim, arm low.
const uint16_t kFailsafePulses[8] = {1000, 1500, 1500, 1500, 1000, 1500, 1500, 1500};
/// Every pulse is clamped to [kSafeMin, kSafeMax] before it reaches the PPM output [us].
const uint16_t kSafeMin[8] = {1000, 1000, 1000, 1000, 1000, 1000, 1000, 1000};
const uint16_t kSafeMax[8] = {2000, 2000, 2000, 2000, 2000, 2000, 2000, 2000};

/// Failsafe policy (the gateway's defaults): hold after 100 ms, failsafe after 300 ms, re-arm
/// after a disarm and 5 consecutive armed frames.
const uint32_t kHoldAfterUs = 100000;
const uint32_t kFailsafeAfterUs = 300000;
const uint8_t kArmFrames = 5;

/// PPM polarity: level of the 300 us separator pulses. The DX6i trainer input idles high, so
/// its separators are low (check with a scope on the radio you use).
const bool kSeparatorHigh = false;
/// Also drive the inverted waveform on OC1B (D10), e.g. to try the other polarity by re-wiring.
const bool kInvertedCopyOnOc1b = true;
/// Reset the chip if loop() stalls for 250 ms. Off by default: the Pro Mini's old bootloader
/// can loop forever after a watchdog reset; enable only with Optiboot.
const bool kUseWatchdog = false;

}  // namespace relay_config

#endif  // WINGSWARM_PPM_RELAY_CONFIG_H
