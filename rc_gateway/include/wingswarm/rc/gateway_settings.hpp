#pragma once
// Everything rc_gateway reads from its YAML file, with defaults and units, validated on load.

#include <cstdint>
#include <string>

#include "rc_shared/failsafe.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/rc/channel_map.hpp"

namespace wingswarm::rc {

struct GatewaySettings {
  core::AgentId agent_id = 0;  ///< the plane whose commands are forwarded
  int domain_id = 0;           ///< DDS domain of the swarm
  bool udp_only = false;       ///< DDS over UDPv4 only (across namespaces and machines)
  std::string serial_port = "/dev/ttyUSB0";
  std::uint32_t baud = 250000;      ///< must be reachable by the relay's 8 MHz UART [baud]
  double rate_hz = 50.0;            ///< MSP_SET_RAW_RC frames per second [Hz]
  double health_rate_hz = 10.0;     ///< link-health samples per second [Hz]
  double hold_after_s = 0.100;      ///< no fresh command: hold [s]
  double failsafe_after_s = 0.300;  ///< no fresh command: failsafe [s]
  int arm_frames = 5;               ///< consecutive fresh armed commands to (re-)arm
  double ack_timeout_s = 0.100;     ///< a frame not acknowledged within this is lost [s]
  /// Enter failsafe when armed and no acknowledgement came for failsafe_after_s (the relay is
  /// then in failsafe itself and waits for a re-arm).
  bool ack_loss_failsafe = true;
  /// Reject commands whose stamp is further than this from the wall clock [s]; 0: off
  /// (simulation stamps are not wall-clock times).
  double max_command_age_s = 0.0;
  std::string calibration_file;  ///< absolute path after loading
  Calibration calibration = default_calibration();

  /// The failsafe timings in the shared state machine's units.
  FailsafePolicy policy() const;
};

/// Reads and validates a gateway file; `calibration:` is resolved relative to the file.
/// @throws core::ConfigError naming the file, the key and the bad value.
GatewaySettings load_gateway_settings(const std::string& path);
GatewaySettings parse_gateway_settings(const core::ConfigNode& root);
/// A multi-line summary of the settings (what the loader read).
std::string describe(const GatewaySettings& settings);

}  // namespace wingswarm::rc
