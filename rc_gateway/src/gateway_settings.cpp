#include "wingswarm/rc/gateway_settings.hpp"

#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "rc_shared/uart_baud.hpp"

namespace wingswarm::rc {

FailsafePolicy GatewaySettings::policy() const {
  FailsafePolicy p;
  p.hold_after_us = static_cast<std::uint32_t>(hold_after_s * 1e6 + 0.5);
  p.failsafe_after_us = static_cast<std::uint32_t>(failsafe_after_s * 1e6 + 0.5);
  p.arm_frames = static_cast<std::uint8_t>(arm_frames);
  return p;
}

GatewaySettings parse_gateway_settings(const core::ConfigNode& root) {
  root.expect_only({"agent_id", "dds", "serial", "rate", "health_rate", "failsafe", "ack_timeout",
                    "ack_loss_failsafe", "max_command_age", "calibration"});
  GatewaySettings s;
  s.agent_id = static_cast<core::AgentId>(root.integer_in_or("agent_id", 0, 1 << 30, -1));
  if (!root.has("agent_id")) root.fail("missing key 'agent_id' (the plane to forward)");
  if (root.has("dds")) {
    const auto dds = root["dds"];
    dds.expect_only({"domain", "transport"});
    s.domain_id = dds.integer_in_or("domain", 0, 232, s.domain_id);
    const auto transport = dds.string_or("transport", "default");
    if (transport != "default" && transport != "udp") {
      dds["transport"].fail("must be 'default' or 'udp'");
    }
    s.udp_only = transport == "udp";
  }
  if (root.has("serial")) {
    const auto serial = root["serial"];
    serial.expect_only({"port", "baud"});
    s.serial_port = serial.string_or("port", s.serial_port);
    s.baud = static_cast<std::uint32_t>(
        serial.integer_in_or("baud", 1200, 1000000, static_cast<int>(s.baud)));
    if (!baud_reachable(kRelayCpuHz, s.baud)) {
      std::ostringstream os;
      os << "the relay's 8 MHz UART cannot make this rate (error "
         << baud_error_permille(kRelayCpuHz, s.baud) / 10.0
         << " %); use 250000, 100000, 76800 or 38400";
      serial["baud"].fail(os.str());
    }
  }
  s.rate_hz = root.number_in_or("rate", 10.0, 100.0, s.rate_hz);
  s.health_rate_hz = root.number_in_or("health_rate", 0.5, 100.0, s.health_rate_hz);
  if (root.has("failsafe")) {
    const auto fs = root["failsafe"];
    fs.expect_only({"hold_after", "failsafe_after", "arm_frames"});
    s.hold_after_s = fs.number_in_or("hold_after", 0.02, 2.0, s.hold_after_s);
    s.failsafe_after_s = fs.number_in_or("failsafe_after", 0.04, 5.0, s.failsafe_after_s);
    s.arm_frames = fs.integer_in_or("arm_frames", 1, 50, s.arm_frames);
    if (s.failsafe_after_s <= s.hold_after_s) {
      fs["failsafe_after"].fail("must be longer than hold_after");
    }
  }
  if (1.0 / s.rate_hz >= s.hold_after_s) {
    root["rate"].fail("a frame period must be shorter than failsafe.hold_after");
  }
  s.ack_timeout_s = root.number_in_or("ack_timeout", 0.005, 1.0, s.ack_timeout_s);
  s.ack_loss_failsafe = root.boolean_or("ack_loss_failsafe", s.ack_loss_failsafe);
  s.max_command_age_s = root.number_in_or("max_command_age", 0.0, 10.0, s.max_command_age_s);
  if (root.has("calibration")) {
    const auto node = root["calibration"];
    std::filesystem::path path = node.string();
    if (path.is_relative()) path = std::filesystem::path(root.origin()).parent_path() / path;
    s.calibration_file = path.lexically_normal().string();
    s.calibration = load_calibration_file(s.calibration_file);
  }
  return s;
}

GatewaySettings load_gateway_settings(const std::string& path) {
  return parse_gateway_settings(core::ConfigNode::load_file(path));
}

std::string describe(const GatewaySettings& s) {
  std::ostringstream os;
  os << "agent_id " << s.agent_id << ", DDS domain " << s.domain_id
     << (s.udp_only ? " (UDPv4 only)" : "") << "\n"
     << "serial " << s.serial_port << " at " << s.baud << " baud, " << s.rate_hz
     << " Hz frames, health at " << s.health_rate_hz << " Hz\n"
     << "failsafe: hold after " << s.hold_after_s * 1e3 << " ms, failsafe after "
     << s.failsafe_after_s * 1e3 << " ms, re-arm after " << s.arm_frames
     << " fresh frames; ack timeout " << s.ack_timeout_s * 1e3 << " ms, ack-loss failsafe "
     << (s.ack_loss_failsafe ? "on" : "off") << "\n"
     << "calibration " << (s.calibration_file.empty() ? "(built-in default)" : s.calibration_file)
     << ":";
  for (std::size_t i = 0; i < s.calibration.channels.size(); ++i) {
    const auto& c = s.calibration.channels[i];
    os << "\n  ch" << i + 1 << " " << to_string(c.function) << " [" << c.safe_min_us << ", "
       << c.safe_max_us << "] us";
    for (const auto& p : c.points) os << "  " << p.value << "->" << p.pulse_us;
  }
  return os.str();
}

}  // namespace wingswarm::rc
