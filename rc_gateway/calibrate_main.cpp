// rc_calibrate: the bench tool for a plane's channel calibration.
//   set     hold one channel at a pulse width through the relay (to measure the throw)
//   record  write a measured point (value at pulse) into the calibration file
//   trim    set a surface's failsafe value (neutral or glide trim) in the calibration file
//   show    check a calibration file and print its table and the relay's failsafe pulses
// The relay is armed the regular way (arm low, then arm high); every other channel sits at its
// failsafe pulse, and the throttle channel is refused unless --allow-throttle is given.

#include <CLI/CLI.hpp>
#include <array>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <thread>

#include "rc_shared/rc_frame.hpp"
#include "rc_shared/uart_baud.hpp"
#include "wingswarm/rc/channel_map.hpp"
#include "wingswarm/rc/serial_port.hpp"

namespace rc = wingswarm::rc;

namespace {

rc::Calibration load_or_default(const std::string& path) {
  if (!path.empty() && std::filesystem::exists(path)) return rc::load_calibration_file(path);
  return rc::default_calibration();
}

void print_table(const rc::ChannelMap& map) {
  const auto& cal = map.calibration();
  std::printf("%-4s %-9s %-36s %-12s %s\n", "ch", "function", "points value->us", "safe us",
              "failsafe us");
  for (std::size_t i = 0; i < cal.channels.size(); ++i) {
    const auto& c = cal.channels[i];
    std::string points;
    for (const auto& p : c.points)
      points += std::to_string(p.value).substr(0, 6) + "->" +
                std::to_string(static_cast<int>(p.pulse_us)) + " ";
    std::printf("%-4zu %-9s %-36s %4u-%-7u %u\n", i + 1, rc::to_string(c.function).c_str(),
                points.c_str(), c.safe_min_us, c.safe_max_us, map.failsafe()[i]);
  }
  std::printf(
      "\nrelay_config.h to match:\n  kChannelCount = %u; kArmChannel = %u;\n  kFailsafePulses = {",
      map.count(), map.arm_channel());
  for (std::size_t i = 0; i < map.count(); ++i)
    std::printf("%s%u", i ? ", " : "", map.failsafe()[i]);
  std::printf("};\n");
}

// Streams frames at 50 Hz for `seconds`: arm low for 0.5 s (the relay needs a disarm), then arm
// high with `channel` at `pulse`. Prints acknowledgements seen. Pacing by sleep is fine here: it
// is a bench tool, not a control loop.
int stream(const rc::ChannelMap& map, const std::string& port, std::uint32_t baud,
           std::size_t channel, std::uint16_t pulse, double seconds) {
  rc::SerialPort serial(port, baud);
  rc::MspDecoder decoder(16);
  rc::MspFrame reply;
  std::uint64_t sent = 0;
  std::uint64_t acked = 0;
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  std::array<std::uint8_t, rc::kMspMaxFrameSize> bytes{};
  std::array<std::uint8_t, 256> rx{};
  while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(seconds)) {
    const bool arming = std::chrono::steady_clock::now() - start < std::chrono::milliseconds(500);
    rc::Pulses p = map.failsafe();
    if (!arming) {
      p[map.arm_channel()] = rc::kArmedPulse;
      p[channel] = pulse;
    }
    const auto n = rc::encode_set_raw_rc(p.data(), map.count(), bytes.data(), bytes.size());
    serial.write(bytes.data(), n);
    ++sent;
    for (std::size_t got = serial.read(rx.data(), rx.size()); got > 0;
         got = serial.read(rx.data(), rx.size())) {
      for (std::size_t i = 0; i < got; ++i) {
        decoder.push(rx[i]);
        while (decoder.poll(&reply)) acked += reply.direction == rc::MspDirection::kReply ? 1 : 0;
      }
    }
    next += std::chrono::milliseconds(20);
    std::this_thread::sleep_until(next);
  }
  std::printf("sent %llu frames, %llu acknowledged%s\n", static_cast<unsigned long long>(sent),
              static_cast<unsigned long long>(acked),
              acked == 0 ? " (is the relay connected?)" : "");
  return acked > 0 ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rc_calibrate: measure and write a plane's channel calibration"};
  app.require_subcommand(1);
  std::string file;
  std::string port = "/dev/ttyUSB0";
  std::uint32_t baud = 250000;
  std::size_t channel = 0;
  int pulse = 1500;
  double seconds = 10.0;
  bool allow_throttle = false;
  std::string function;
  double value = 0.0;

  auto* set = app.add_subcommand("set", "hold one channel at a pulse width through the relay");
  set->add_option("--calibration", file,
                  "calibration YAML (layout and failsafe pulses); default layout if absent");
  set->add_option("--port", port, "serial port");
  set->add_option("--baud", baud, "serial rate [baud]");
  set->add_option("--channel", channel, "channel number, 1-based")
      ->required()
      ->check(CLI::Range(1, 8));
  set->add_option("--pulse", pulse, "pulse width [us]")->required()->check(CLI::Range(800, 2200));
  set->add_option("--seconds", seconds, "how long to hold it [s]")->check(CLI::Range(0.5, 600.0));
  set->add_flag("--allow-throttle", allow_throttle,
                "allow moving the throttle channel (prop off!)");

  auto* record = app.add_subcommand("record", "write a measured point into the calibration file");
  record
      ->add_option("--calibration", file,
                   "calibration YAML to update (created with the default layout)")
      ->required();
  record->add_option("--function", function, "throttle, aileron, elevator or rudder")->required();
  record->add_option("--value", value, "measured deflection [rad] (throttle: 0 or 1)")->required();
  record->add_option("--pulse", pulse, "pulse width that gave it [us]")
      ->required()
      ->check(CLI::Range(800, 2200));

  auto* trim = app.add_subcommand("trim", "set a surface's failsafe value (neutral or glide trim)");
  trim->add_option("--calibration", file,
                   "calibration YAML to update (created with the default layout)")
      ->required();
  trim->add_option("--function", function, "aileron, elevator or rudder")->required();
  trim->add_option("--value", value, "deflection sent in failsafe and while disarmed [rad]")
      ->required();

  auto* show = app.add_subcommand("show", "check a calibration file and print its table");
  show->add_option("--calibration", file, "calibration YAML")->required()->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);

  try {
    if (*show) {
      print_table(rc::ChannelMap(rc::load_calibration_file(file)));
      return 0;
    }
    if (*record || *trim) {
      const auto f = rc::channel_function_from_string(function);
      if (!f || *f == rc::ChannelFunction::kArm || *f == rc::ChannelFunction::kConstant ||
          (*trim && *f == rc::ChannelFunction::kThrottle)) {
        throw std::invalid_argument(
            "--function " + function + ": expected " +
            (*trim ? "aileron, elevator or rudder" : "throttle, aileron, elevator or rudder"));
      }
      auto cal = load_or_default(file);
      for (auto& c : cal.channels) {
        if (c.function != *f) continue;
        if (*trim) {
          c.failsafe_value = value;
          continue;
        }
        // A point at the same value (or, for an end point, beyond the old end) replaces it.
        std::erase_if(c.points, [&](const rc::CalibrationPoint& p) { return p.value == value; });
        c.points.push_back({value, static_cast<double>(pulse)});
        std::sort(c.points.begin(), c.points.end(),
                  [](const rc::CalibrationPoint& a, const rc::CalibrationPoint& b) {
                    return a.value < b.value;
                  });
        if (c.points.size() > 3) {
          // Keep the outermost two and the one nearest zero (the neutral).
          auto mid = std::min_element(
              c.points.begin() + 1, c.points.end() - 1,
              [](const auto& a, const auto& b) { return std::abs(a.value) < std::abs(b.value); });
          c.points = {c.points.front(), *mid, c.points.back()};
        }
      }
      const rc::ChannelMap checked(cal);  // refuses to write an unusable calibration
      const std::string tmp = file + ".tmp";
      {
        std::ofstream out(tmp);
        out << "# Channel calibration written by rc_calibrate: value [rad or throttle 0..1] -> "
               "pulse [us].\n"
            << rc::to_yaml(cal);
        if (!out) throw std::runtime_error(tmp + ": cannot write");
      }
      std::filesystem::rename(tmp, file);
      std::printf("wrote %s\n", file.c_str());
      print_table(checked);
      return 0;
    }
    const rc::ChannelMap map(load_or_default(file));
    const std::size_t index = channel - 1;
    if (index >= map.count())
      throw std::invalid_argument("--channel " + std::to_string(channel) + ": the layout has " +
                                  std::to_string(map.count()) + " channels");
    const auto& c = map.calibration().channels[index];
    if (c.function == rc::ChannelFunction::kArm)
      throw std::invalid_argument("--channel: the arm channel is set by the tool itself");
    if (c.function == rc::ChannelFunction::kThrottle && !allow_throttle) {
      throw std::invalid_argument(
          "--channel: that is the throttle; remove the propeller and pass --allow-throttle");
    }
    if (!rc::baud_reachable(rc::kRelayCpuHz, baud))
      throw std::invalid_argument("--baud: the relay cannot make this rate");
    std::printf("channel %zu (%s) at %d us for %.1f s on %s\n", channel,
                rc::to_string(c.function).c_str(), pulse, seconds, port.c_str());
    return stream(map, port, baud, index, static_cast<std::uint16_t>(pulse), seconds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rc_calibrate: %s\n", e.what());
    return 1;
  }
}
