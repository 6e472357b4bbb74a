// The gateway's YAML: the example files load, bad values are rejected naming file, key, value.

#include "wingswarm/rc/gateway_settings.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace wingswarm::rc {
namespace {

std::string config_dir() {
  const char* src = std::getenv("WINGSWARM_SOURCE_DIR");
  return std::string(src != nullptr ? src : ".") + "/rc_gateway/config";
}

std::string error_of(const std::string& text) {
  try {
    parse_gateway_settings(core::ConfigNode::parse(text, "gw.yaml"));
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(RcGatewaySettings, ExampleConfigLoadsWithItsCalibration) {
  const auto s = load_gateway_settings(config_dir() + "/rc_gateway.yaml");
  EXPECT_EQ(s.agent_id, 1U);
  EXPECT_EQ(s.baud, 250000U);
  EXPECT_DOUBLE_EQ(s.rate_hz, 50.0);
  EXPECT_EQ(s.policy().hold_after_us, 100000U);
  EXPECT_EQ(s.policy().failsafe_after_us, 300000U);
  EXPECT_EQ(s.policy().arm_frames, 5);
  EXPECT_NE(s.calibration_file.find("calibration_example.yaml"), std::string::npos);
  ASSERT_EQ(s.calibration.channels.size(), 5U);
  EXPECT_DOUBLE_EQ(s.calibration.channels[2].failsafe_value, -0.05);
  EXPECT_NO_THROW(ChannelMap{s.calibration});
  EXPECT_FALSE(describe(s).empty());
}

TEST(RcGatewaySettings, SimConfigUsesTheDefaultCalibration) {
  const auto s = load_gateway_settings(config_dir() + "/rc_gateway_sim.yaml");
  EXPECT_TRUE(s.calibration_file.empty());
  EXPECT_EQ(s.calibration.channels.size(), 5U);
}

TEST(RcGatewaySettings, BaudRatesThe8MHzRelayCannotMakeAreRejected) {
  const auto e = error_of("agent_id: 1\nserial: {baud: 115200}\n");
  EXPECT_NE(e.find("gw.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("serial.baud"), std::string::npos) << e;
  EXPECT_NE(e.find("115200"), std::string::npos) << e;
  for (const char* ok : {"250000", "100000", "76800", "38400"}) {
    EXPECT_EQ(error_of(std::string("agent_id: 1\nserial: {baud: ") + ok + "}\n"), "accepted") << ok;
  }
}

TEST(RcGatewaySettings, InconsistentOrUnknownSettingsAreRejected) {
  EXPECT_NE(error_of("serial: {port: /dev/null}\n").find("agent_id"), std::string::npos);
  EXPECT_NE(error_of("agent_id: 1\nfailsafe: {hold_after: 0.3, failsafe_after: 0.2}\n")
                .find("failsafe.failsafe_after"),
            std::string::npos);
  EXPECT_NE(error_of("agent_id: 1\nrate: 5\n").find("rate"), std::string::npos);
  EXPECT_NE(error_of("agent_id: 1\nrate: 20\nfailsafe: {hold_after: 0.04, failsafe_after: 0.3}\n")
                .find("hold_after"),
            std::string::npos);
  EXPECT_NE(error_of("agent_id: 1\nbaud: 250000\n").find("unknown key 'baud'"), std::string::npos);
  EXPECT_NE(error_of("agent_id: 1\ndds: {transport: tcp}\n").find("dds.transport"),
            std::string::npos);
  EXPECT_NE(
      error_of("agent_id: 1\ncalibration: /nonexistent/cal.yaml\n").find("/nonexistent/cal.yaml"),
      std::string::npos);
}

}  // namespace
}  // namespace wingswarm::rc
