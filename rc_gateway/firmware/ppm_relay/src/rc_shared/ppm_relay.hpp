#ifndef WINGSWARM_RC_SHARED_PPM_RELAY_HPP
#define WINGSWARM_RC_SHARED_PPM_RELAY_HPP
// The relay's behaviour without its hardware: serial bytes in; the PPM channels and the
// acknowledgement bytes out. The sketch feeds it from the UART and copies its channels into the
// PPM schedule; the host tests run exactly this code. Plain C++11, no allocation.

#include <stddef.h>
#include <stdint.h>

#include "failsafe.hpp"
#include "msp.hpp"
#include "rc_frame.hpp"

namespace wingswarm {
namespace rc {

/// What the relay is built with (the sketch's relay_config.h fills it in).
struct RelaySettings {
  RcFrameRules rules;                      ///< channel count and arm channel
  uint16_t failsafe_pulses[kMaxChannels];  ///< output when disarmed or in failsafe [us]
  uint16_t safe_min[kMaxChannels];         ///< per-channel output clamp [us]
  uint16_t safe_max[kMaxChannels];
  FailsafePolicy policy;
};

/// Counters of the relay (wrap at 2^32).
struct RelayStats {
  uint32_t frames_applied;  ///< valid MSP_SET_RAW_RC frames fed to the failsafe machine
  uint32_t acks_sent;       ///< acknowledgements queued
  uint32_t acks_dropped;    ///< acknowledgements lost because the transmit queue was full
  uint32_t clamped;         ///< pulses moved into their safe range
};

/// True if the settings are usable (rules valid, policy valid, safe_min <= failsafe <= safe_max).
bool relay_settings_valid(const RelaySettings& settings);

class PpmRelay {
 public:
  /// Settings must be valid (relay_settings_valid); invalid channel counts are clamped.
  explicit PpmRelay(const RelaySettings& settings);

  /// One byte from the serial port, received at now_us.
  void receive(uint8_t byte, uint32_t now_us);
  /// Lets time pass (call often: at least once per millisecond on the chip).
  void update(uint32_t now_us) { failsafe_.update(now_us); }

  /// Channels to generate now [us] (count() entries).
  const uint16_t* channels() const { return failsafe_.output(); }
  uint8_t count() const { return failsafe_.count(); }
  LinkState state() const { return failsafe_.state(); }

  /// Next byte to transmit, if any.
  bool take_tx_byte(uint8_t* byte);
  /// The byte take_tx_byte() would give, left queued.
  bool peek_tx_byte(uint8_t* byte) const;
  size_t tx_pending() const { return tx_count_; }

  const RelayStats& stats() const { return stats_; }
  const MspDecoderStats& decoder_stats() const { return decoder_.stats(); }
  const FailsafeStateMachine& failsafe() const { return failsafe_; }

 private:
  static bool accept(const MspFrame& frame, void* self);
  void queue_ack();

  static const size_t kTxCapacity = 4 * kMspOverhead;  ///< four acknowledgements [bytes]

  RelaySettings settings_;
  MspDecoder decoder_;
  FailsafeStateMachine failsafe_;
  RcFrame parsed_;  ///< filled by accept() for the candidate poll() returns
  MspFrame frame_;
  uint8_t tx_[kTxCapacity];
  size_t tx_head_;
  size_t tx_count_;
  RelayStats stats_;
};

}  // namespace rc
}  // namespace wingswarm

#endif  // WINGSWARM_RC_SHARED_PPM_RELAY_HPP
