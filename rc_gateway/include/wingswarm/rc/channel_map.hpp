#pragma once
// From an actuator command to calibrated pulse widths: one linear calibration per channel, built
// from measured end points (and optionally the measured neutral), in the configured channel
// order, clamped to each channel's safe pulse range. Bad calibrations are rejected when built.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "rc_shared/rc_frame.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::rc {

/// What a channel carries.
enum class ChannelFunction : std::uint8_t {
  kThrottle,  ///< command throttle [0, 1]
  kAileron,   ///< right-aileron deflection [rad]
  kElevator,  ///< [rad]
  kRudder,    ///< [rad]
  kArm,       ///< kArmedPulse when armed, kDisarmedPulse otherwise
  kConstant,  ///< a fixed pulse (unused or auxiliary channels)
};

std::string to_string(ChannelFunction f);
/// The function named `name` ("throttle", "aileron", ...), if any.
std::optional<ChannelFunction> channel_function_from_string(const std::string& name);

/// A measured point: the physical value (rad, or throttle in [0, 1]) at a pulse width [us].
struct CalibrationPoint {
  double value = 0.0;
  double pulse_us = 1500.0;
};

/// One channel's calibration.
struct ChannelCalibration {
  ChannelFunction function = ChannelFunction::kConstant;
  /// Two (end points) or three (end points and neutral) points, by increasing value; pulses
  /// strictly monotonic (decreasing for a reversed servo). Unused for kArm and kConstant.
  std::vector<CalibrationPoint> points;
  std::uint16_t safe_min_us = 1000;  ///< no pulse below this is ever sent [us]
  std::uint16_t safe_max_us = 2000;  ///< no pulse above this is ever sent [us]
  /// Physical value sent in failsafe: 0 for throttle (off), neutral or glide trim for surfaces.
  double failsafe_value = 0.0;
  std::uint16_t constant_us = 1500;  ///< pulse of a kConstant channel [us]
};

/// All channels, in the order they go on the wire and in the PPM frame.
struct Calibration {
  std::vector<ChannelCalibration> channels;
};

/// The default layout: throttle, aileron, elevator, rudder (Spektrum order), then arm; nominal
/// 1000-2000 us end points at +-0.5 rad (replace with measured ones before flying).
Calibration default_calibration();

/// Reads a calibration (the `channels:` list). @throws core::ConfigError naming file, key, value.
Calibration load_calibration(const core::ConfigNode& node);
Calibration load_calibration_file(const std::string& path);
/// The YAML text of a calibration (what load_calibration reads back).
std::string to_yaml(const Calibration& calibration);

/// Pulses for one frame [us]; entries past count are 0.
using Pulses = std::array<std::uint16_t, kMaxChannels>;

class ChannelMap {
 public:
  /// @throws std::invalid_argument with the channel and the reason if the calibration is
  ///         unusable (missing or repeated function, bad points, failsafe outside the range...).
  explicit ChannelMap(Calibration calibration);

  /// The pulses for a command; std::nullopt if a value is not finite (never a wrong pulse).
  std::optional<Pulses> map(const core::ActuatorCommand& command) const;
  /// Failsafe pulses: throttle off, surfaces at their failsafe value, arm low.
  const Pulses& failsafe() const { return failsafe_; }
  /// One channel's pulse for a physical value (clamped to the measured and safe ranges) [us].
  std::uint16_t pulse(std::size_t channel, double value) const;

  /// The inverse of the calibration: the physical value of a surface or throttle channel whose
  /// pulse is `pulse_us` (clamped to the measured range; what the plane does with the pulse a
  /// relay puts out), or NaN for an arm or constant channel.
  double value(std::size_t channel, double pulse_us) const;
  /// The command a plane flies from one frame's pulses (`count()` entries): each function's
  /// value() (a function without a channel: 0), armed from the arm channel.
  core::ActuatorCommand command(const std::uint16_t* pulses) const;

  std::uint8_t count() const { return static_cast<std::uint8_t>(calibration_.channels.size()); }
  std::uint8_t arm_channel() const { return arm_channel_; }
  RcFrameRules rules() const { return {count(), arm_channel_}; }
  const Calibration& calibration() const { return calibration_; }

 private:
  Calibration calibration_;
  Pulses failsafe_{};
  std::uint8_t arm_channel_ = 0;
};

}  // namespace wingswarm::rc
