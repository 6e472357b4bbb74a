#pragma once
// The gateway's control cycle without threads, sockets or clocks: commands in, one MSP frame per
// tick out, acknowledgement bytes in, link health out. Time is an argument [us, monotonic].

#include <array>
#include <cstddef>
#include <cstdint>

#include "rc_shared/failsafe.hpp"
#include "rc_shared/msp.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/rc/channel_map.hpp"
#include "wingswarm/rc/gateway_settings.hpp"
#include "wingswarm/rc/link_monitor.hpp"

namespace wingswarm::rc {

/// What happened to a command.
enum class CommandResult : std::uint8_t {
  kAccepted,    ///< fresh: fed to the failsafe machine
  kWrongAgent,  ///< another plane's command
  kDuplicate,   ///< stamp not newer than the last accepted one
  kTooOld,      ///< stamp too far from the wall clock (max_command_age_s)
  kInvalid,     ///< a value is not finite or out of its range
};

/// One frame to write to the serial port.
struct OutgoingFrame {
  std::array<std::uint8_t, kMspMaxFrameSize> bytes{};
  std::size_t size = 0;
  Pulses pulses{};  ///< what it carries [us]
  LinkState state = LinkState::kDisarmed;
};

/// The gateway's view of the link, as published on the rc_link_health topic.
struct LinkHealth {
  core::AgentId agent_id = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_acknowledged = 0;
  double round_trip_time_s = -1.0;  ///< last round trip [s]; -1 before the first
  double last_ack_age_s = -1.0;     ///< since the last acknowledgement [s]; -1 before the first
  LinkState state = LinkState::kDisarmed;
  Pulses channels{};  ///< pulses last sent [us]
  std::size_t channel_count = 0;  ///< channels configured: those of `channels` that are sent
};

/// Counters of what the gateway dropped.
struct GatewayCounters {
  std::uint64_t commands_accepted = 0;
  std::uint64_t commands_wrong_agent = 0;
  std::uint64_t commands_duplicate = 0;
  std::uint64_t commands_too_old = 0;
  std::uint64_t commands_invalid = 0;
  std::uint64_t error_replies = 0;      ///< '!' frames from the relay
  std::uint64_t unexpected_frames = 0;  ///< valid frames that are not acknowledgements
  std::uint64_t ack_loss_trips = 0;     ///< failsafe entered because acknowledgements stopped
};

class RcGateway {
 public:
  /// @throws std::invalid_argument if the settings or the calibration are unusable.
  explicit RcGateway(const GatewaySettings& settings);

  /// A command received at now_us. `wall_time_s` is the swarm clock at reception, used only
  /// when max_command_age_s > 0.
  CommandResult on_command(const core::ActuatorCommand& command, std::uint64_t now_us,
                           double wall_time_s = 0.0);
  /// The frame to send at now_us (call at the frame rate); advances the failsafe machine.
  OutgoingFrame tick(std::uint64_t now_us);
  /// Bytes read from the serial port at now_us.
  void on_serial_bytes(const std::uint8_t* data, std::size_t size, std::uint64_t now_us);

  LinkHealth health(std::uint64_t now_us) const;
  LinkState state() const { return failsafe_.state(); }
  const GatewayCounters& counters() const { return counters_; }
  const MspDecoderStats& decoder_stats() const { return decoder_.stats(); }
  const LinkMonitor& monitor() const { return monitor_; }
  const ChannelMap& channel_map() const { return map_; }
  const GatewaySettings& settings() const { return settings_; }

 private:
  static std::uint32_t clock32(std::uint64_t now_us) { return static_cast<std::uint32_t>(now_us); }

  GatewaySettings settings_;
  ChannelMap map_;
  FailsafeStateMachine failsafe_;
  MspDecoder decoder_;
  LinkMonitor monitor_;
  GatewayCounters counters_;
  bool have_stamp_ = false;
  double last_stamp_s_ = 0.0;
  std::uint64_t link_reference_us_ = 0;  ///< last acknowledgement, or when the link (re)armed
  LinkState previous_state_ = LinkState::kDisarmed;
  Pulses last_sent_{};
};

}  // namespace wingswarm::rc
