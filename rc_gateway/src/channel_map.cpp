#include "wingswarm/rc/channel_map.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace wingswarm::rc {

namespace {

struct FunctionName {
  ChannelFunction function;
  const char* name;
};
constexpr FunctionName kFunctionNames[] = {
    {ChannelFunction::kThrottle, "throttle"}, {ChannelFunction::kAileron, "aileron"},
    {ChannelFunction::kElevator, "elevator"}, {ChannelFunction::kRudder, "rudder"},
    {ChannelFunction::kArm, "arm"},           {ChannelFunction::kConstant, "constant"},
};

bool uses_points(ChannelFunction f) {
  return f != ChannelFunction::kArm && f != ChannelFunction::kConstant;
}

[[noreturn]] void reject(std::size_t channel, ChannelFunction f, const std::string& why) {
  throw std::invalid_argument("calibration channel " + std::to_string(channel) + " (" +
                              to_string(f) + "): " + why);
}

// Piecewise-linear interpolation through the points, the value clamped to the measured range.
double interpolate(const std::vector<CalibrationPoint>& points, double value) {
  if (value <= points.front().value) return points.front().pulse_us;
  if (value >= points.back().value) return points.back().pulse_us;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (value <= points[i].value) {
      const auto& a = points[i - 1];
      const auto& b = points[i];
      return a.pulse_us + (value - a.value) * (b.pulse_us - a.pulse_us) / (b.value - a.value);
    }
  }
  return points.back().pulse_us;
}

// Its inverse: the value at a pulse, clamped to the measured end points (pulses may run either
// way: a reversed servo's decrease with the value).
double value_at(const std::vector<CalibrationPoint>& points, double pulse_us) {
  const bool rising = points.back().pulse_us > points.front().pulse_us;
  const auto before = [rising](double a, double b) { return rising ? a <= b : a >= b; };
  if (before(pulse_us, points.front().pulse_us)) return points.front().value;
  if (before(points.back().pulse_us, pulse_us)) return points.back().value;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if (before(pulse_us, points[i].pulse_us)) {
      const auto& a = points[i - 1];
      const auto& b = points[i];
      return a.value + (pulse_us - a.pulse_us) * (b.value - a.value) / (b.pulse_us - a.pulse_us);
    }
  }
  return points.back().value;
}

double command_value(ChannelFunction f, const core::ActuatorCommand& c) {
  switch (f) {
    case ChannelFunction::kThrottle:
      return c.throttle;
    case ChannelFunction::kAileron:
      return c.aileron;
    case ChannelFunction::kElevator:
      return c.elevator;
    case ChannelFunction::kRudder:
      return c.rudder;
    case ChannelFunction::kArm:
    case ChannelFunction::kConstant:
      return 0.0;
  }
  return 0.0;
}

void validate(const Calibration& cal) {
  if (cal.channels.empty() || cal.channels.size() > kMaxChannels) {
    throw std::invalid_argument("calibration: " + std::to_string(cal.channels.size()) +
                                " channels, expected 1 to " + std::to_string(kMaxChannels));
  }
  for (const auto& [function, name] : kFunctionNames) {
    if (function == ChannelFunction::kConstant) continue;
    const auto n =
        std::count_if(cal.channels.begin(), cal.channels.end(),
                      [f = function](const ChannelCalibration& c) { return c.function == f; });
    if (n != 1) {
      throw std::invalid_argument(std::string("calibration: the ") + name + " function appears " +
                                  std::to_string(n) + " times, expected exactly once");
    }
  }
  for (std::size_t i = 0; i < cal.channels.size(); ++i) {
    const auto& c = cal.channels[i];
    if (c.safe_min_us < kWireMinPulse || c.safe_max_us > kWireMaxPulse ||
        c.safe_min_us >= c.safe_max_us) {
      reject(i, c.function,
             "safe range [" + std::to_string(c.safe_min_us) + ", " + std::to_string(c.safe_max_us) +
                 "] us must lie inside [" + std::to_string(kWireMinPulse) + ", " +
                 std::to_string(kWireMaxPulse) + "] with min < max");
    }
    if (c.function == ChannelFunction::kArm) {
      if (c.safe_min_us > kDisarmedPulse || c.safe_max_us < kArmedPulse) {
        reject(i, c.function, "the safe range must include 1000 and 2000 us");
      }
      continue;
    }
    if (c.function == ChannelFunction::kConstant) {
      if (c.constant_us < c.safe_min_us || c.constant_us > c.safe_max_us) {
        reject(i, c.function,
               "pulse " + std::to_string(c.constant_us) + " us is outside the safe range");
      }
      continue;
    }
    if (c.points.size() < 2 || c.points.size() > 3) {
      reject(i, c.function, std::to_string(c.points.size()) + " points, expected 2 or 3");
    }
    for (std::size_t k = 0; k < c.points.size(); ++k) {
      const auto& p = c.points[k];
      if (!std::isfinite(p.value) || !std::isfinite(p.pulse_us))
        reject(i, c.function, "a point is not finite");
      if (p.pulse_us < c.safe_min_us || p.pulse_us > c.safe_max_us) {
        std::ostringstream os;
        os << "point " << k << " pulse " << p.pulse_us << " us is outside the safe range ["
           << c.safe_min_us << ", " << c.safe_max_us << "]";
        reject(i, c.function, os.str());
      }
      if (k > 0) {
        const auto& q = c.points[k - 1];
        if (!(p.value > q.value)) reject(i, c.function, "point values must increase");
        if (p.pulse_us == q.pulse_us) reject(i, c.function, "two points share a pulse width");
        if (k > 1 && ((p.pulse_us > q.pulse_us) != (q.pulse_us > c.points[k - 2].pulse_us))) {
          reject(i, c.function, "pulses must be monotonic in the value");
        }
      }
    }
    if (c.function == ChannelFunction::kThrottle) {
      if (c.points.front().value != 0.0 || c.points.back().value != 1.0) {
        reject(i, c.function, "throttle points must span exactly 0 to 1");
      }
      if (c.failsafe_value != 0.0) reject(i, c.function, "failsafe throttle must be 0 (off)");
    } else if (!std::isfinite(c.failsafe_value) || c.failsafe_value < c.points.front().value ||
               c.failsafe_value > c.points.back().value) {
      reject(i, c.function, "failsafe value must lie inside the measured range");
    }
  }
}

}  // namespace

std::string to_string(ChannelFunction f) {
  for (const auto& [function, name] : kFunctionNames) {
    if (function == f) return name;
  }
  return "unknown";
}

std::optional<ChannelFunction> channel_function_from_string(const std::string& name) {
  for (const auto& [function, n] : kFunctionNames) {
    if (name == n) return function;
  }
  return std::nullopt;
}

Calibration default_calibration() {
  Calibration cal;
  auto surface = [](ChannelFunction f) {
    ChannelCalibration c;
    c.function = f;
    c.points = {{-0.5, 1000.0}, {0.0, 1500.0}, {0.5, 2000.0}};
    return c;
  };
  ChannelCalibration throttle;
  throttle.function = ChannelFunction::kThrottle;
  throttle.points = {{0.0, 1000.0}, {1.0, 2000.0}};
  ChannelCalibration arm;
  arm.function = ChannelFunction::kArm;
  cal.channels = {throttle, surface(ChannelFunction::kAileron), surface(ChannelFunction::kElevator),
                  surface(ChannelFunction::kRudder), arm};
  return cal;
}

Calibration load_calibration(const core::ConfigNode& root) {
  root.expect_only({"channels"});
  const auto list = root["channels"];
  if (!list.is_sequence()) list.fail("expected a list of channels");
  Calibration cal;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const auto node = list.at(i);
    node.expect_only({"function", "points", "safe_min", "safe_max", "failsafe", "pulse"});
    ChannelCalibration c;
    const auto fn = node["function"];
    const auto f = channel_function_from_string(fn.string());
    if (!f) fn.fail("unknown function (throttle, aileron, elevator, rudder, arm, constant)");
    c.function = *f;
    c.safe_min_us = static_cast<std::uint16_t>(
        node.integer_in_or("safe_min", kWireMinPulse, kWireMaxPulse, c.safe_min_us));
    c.safe_max_us = static_cast<std::uint16_t>(
        node.integer_in_or("safe_max", kWireMinPulse, kWireMaxPulse, c.safe_max_us));
    if (uses_points(c.function)) {
      const auto points = node["points"];
      if (!points.is_sequence()) points.fail("expected a list of {value, pulse}");
      for (std::size_t k = 0; k < points.size(); ++k) {
        const auto p = points.at(k);
        p.expect_only({"value", "pulse"});
        c.points.push_back({p.number("value"), p.number_in("pulse", kWireMinPulse, kWireMaxPulse)});
      }
      c.failsafe_value = node.number_or("failsafe", 0.0);
    } else if (c.function == ChannelFunction::kConstant) {
      c.constant_us = static_cast<std::uint16_t>(
          node.integer_in_or("pulse", kWireMinPulse, kWireMaxPulse, c.constant_us));
    }
    cal.channels.push_back(c);
  }
  try {
    validate(cal);
  } catch (const std::invalid_argument& e) {
    throw core::ConfigError(root.origin() + ": channels: " + e.what());
  }
  return cal;
}

Calibration load_calibration_file(const std::string& path) {
  return load_calibration(core::ConfigNode::load_file(path));
}

std::string to_yaml(const Calibration& cal) {
  YAML::Emitter out;
  out.SetDoublePrecision(9);
  out << YAML::BeginMap << YAML::Key << "channels" << YAML::Value << YAML::BeginSeq;
  for (const auto& c : cal.channels) {
    out << YAML::BeginMap << YAML::Key << "function" << YAML::Value << to_string(c.function);
    if (uses_points(c.function)) {
      out << YAML::Key << "points" << YAML::Value << YAML::BeginSeq;
      for (const auto& p : c.points) {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "value" << YAML::Value << p.value
            << YAML::Key << "pulse" << YAML::Value << p.pulse_us << YAML::EndMap;
      }
      out << YAML::EndSeq << YAML::Key << "failsafe" << YAML::Value << c.failsafe_value;
    } else if (c.function == ChannelFunction::kConstant) {
      out << YAML::Key << "pulse" << YAML::Value << c.constant_us;
    }
    out << YAML::Key << "safe_min" << YAML::Value << c.safe_min_us << YAML::Key << "safe_max"
        << YAML::Value << c.safe_max_us << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

ChannelMap::ChannelMap(Calibration calibration) : calibration_(std::move(calibration)) {
  validate(calibration_);
  for (std::size_t i = 0; i < calibration_.channels.size(); ++i) {
    const auto& c = calibration_.channels[i];
    if (c.function == ChannelFunction::kArm) arm_channel_ = static_cast<std::uint8_t>(i);
    failsafe_[i] =
        c.function == ChannelFunction::kArm ? kDisarmedPulse : pulse(i, c.failsafe_value);
  }
}

std::uint16_t ChannelMap::pulse(std::size_t channel, double value) const {
  const auto& c = calibration_.channels.at(channel);
  double us = 0.0;
  switch (c.function) {
    case ChannelFunction::kArm:
      us = value > 0.5 ? kArmedPulse : kDisarmedPulse;
      break;
    case ChannelFunction::kConstant:
      us = c.constant_us;
      break;
    default:
      us = std::isfinite(value) ? interpolate(c.points, value)
                                : interpolate(c.points, c.failsafe_value);
  }
  us = std::clamp(std::round(us), static_cast<double>(c.safe_min_us),
                  static_cast<double>(c.safe_max_us));
  return static_cast<std::uint16_t>(us);
}

std::optional<Pulses> ChannelMap::map(const core::ActuatorCommand& command) const {
  if (!std::isfinite(command.throttle) || !std::isfinite(command.aileron) ||
      !std::isfinite(command.elevator) || !std::isfinite(command.rudder)) {
    return std::nullopt;
  }
  Pulses out{};
  for (std::size_t i = 0; i < calibration_.channels.size(); ++i) {
    const auto f = calibration_.channels[i].function;
    out[i] = pulse(
        i, f == ChannelFunction::kArm ? (command.armed ? 1.0 : 0.0) : command_value(f, command));
  }
  return out;
}

double ChannelMap::value(std::size_t channel, double pulse_us) const {
  const auto& c = calibration_.channels.at(channel);
  if (c.function == ChannelFunction::kArm || c.function == ChannelFunction::kConstant) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return value_at(c.points, pulse_us);
}

core::ActuatorCommand ChannelMap::command(const std::uint16_t* pulses) const {
  core::ActuatorCommand out;
  for (std::size_t i = 0; i < calibration_.channels.size(); ++i) {
    const double v = value(i, pulses[i]);
    switch (calibration_.channels[i].function) {
      case ChannelFunction::kThrottle:
        out.throttle = v;
        break;
      case ChannelFunction::kAileron:
        out.aileron = v;
        break;
      case ChannelFunction::kElevator:
        out.elevator = v;
        break;
      case ChannelFunction::kRudder:
        out.rudder = v;
        break;
      case ChannelFunction::kArm:
        out.armed = pulses[i] >= kArmOnThreshold;
        break;
      case ChannelFunction::kConstant:
        break;
    }
  }
  return out;
}

}  // namespace wingswarm::rc
