// The gateway's YAML config: the shipped examples load, and bad values are named.

#include <gtest/gtest.h>

#include <string>

#include "gateway_config.hpp"

namespace wingswarm::mocap {
namespace {

GatewayConfig parse(const std::string& text) {
  return load_gateway_config(core::ConfigNode::parse(text, "test.yaml"));
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(GatewayConfig, ShippedNatNetExampleLoads) {
  const auto c = load_gateway_config(core::ConfigNode::load_file(
      std::string(WINGSWARM_MOCAP_CONFIG_DIR) + "/natnet.yaml"));
  EXPECT_EQ(c.source, SourceKind::kNatNet);
  EXPECT_TRUE(c.natnet.multicast);
  EXPECT_EQ(c.axes.up, UpAxis::kY);
  ASSERT_EQ(c.planes.size(), 2u);
  EXPECT_EQ(c.planes[0].rigid_body_name, "Plane1");
  EXPECT_EQ(c.planes[1].rigid_body_id, 2);
  EXPECT_DOUBLE_EQ(c.silence_timeout(), 0.015);
}

TEST(GatewayConfig, ShippedVrpnExampleLoadsAndStripsTheHostFromDeviceNames) {
  const auto c = load_gateway_config(core::ConfigNode::load_file(
      std::string(WINGSWARM_MOCAP_CONFIG_DIR) + "/vrpn.yaml"));
  EXPECT_EQ(c.source, SourceKind::kVrpn);
  EXPECT_EQ(c.vrpn.port, 3883);
  ASSERT_EQ(c.planes.size(), 2u);
  EXPECT_EQ(c.planes[0].rigid_body_name, "Plane1");
}

TEST(GatewayConfig, DefaultsNeedOnlySourceAndPlanes) {
  const auto c = parse("source: natnet\nplanes:\n  - {agent_id: 3, rigid_body_id: 1}\n");
  EXPECT_EQ(c.natnet.command_port, 1510);
  EXPECT_EQ(c.frame_rate, 100.0);
  EXPECT_EQ(c.estimator.velocity_cutoff, 0.0);
}

TEST(GatewayConfig, NatNetDiscoveryVersionAndEchoKeys) {
  const auto c = parse(
      "source: natnet\nnatnet: {server_address: auto, discovery_address: 192.168.1.255, "
      "version: '4.1', echo_interval: 0.25}\nplanes:\n  - {agent_id: 3, rigid_body_id: 1}\n");
  EXPECT_TRUE(c.natnet.discover());
  EXPECT_EQ(c.natnet.discovery_address, "192.168.1.255");
  EXPECT_EQ(c.natnet.version, (natnet::Version{4, 1, 0, 0}));
  EXPECT_EQ(c.natnet.echo_interval, 0.25);
  const auto d = parse("source: natnet\nplanes:\n  - {agent_id: 3, rigid_body_id: 1}\n");
  EXPECT_FALSE(d.natnet.discover());
  EXPECT_EQ(d.natnet.version.major, 0) << "auto";
  const std::string e = error_of(
      "source: natnet\nnatnet: {version: '2.9'}\nplanes: [{agent_id: 1, rigid_body: A}]\n");
  EXPECT_NE(e.find("version"), std::string::npos) << e;
  EXPECT_NE(e.find("3.0 or later"), std::string::npos) << e;
}

TEST(GatewayConfig, ErrorsNameTheFileTheKeyAndTheValue) {
  const std::string e = error_of(
      "source: natnet\nnatnet: {server_address: 10.0.0.300}\nplanes: [{agent_id: 1, rigid_body: A}]\n");
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("server_address"), std::string::npos) << e;
  EXPECT_NE(e.find("10.0.0.300"), std::string::npos) << e;
  EXPECT_NE(error_of("source: optitrack\nplanes: [{agent_id: 1, rigid_body: A}]\n").find("optitrack"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\naxes: {up: x}\nplanes: [{agent_id: 1, rigid_body: A}]\n")
                .find("up"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\nfrmae_rate: 100\nplanes: [{agent_id: 1, rigid_body: A}]\n")
                .find("frmae_rate"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\nplanes: [{agent_id: 1}]\n").find("rigid_body"),
            std::string::npos);
  EXPECT_NE(error_of("source: vrpn\nplanes: [{agent_id: 1, rigid_body_id: 2}]\n").find("rigid_body_id"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\nplanes: [{agent_id: 1, rigid_body: A}, {agent_id: 1, rigid_body: B}]\n")
                .find("bound twice"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\nestimator: {max_speed: -1}\nplanes: [{agent_id: 1, rigid_body: A}]\n")
                .find("max_speed"),
            std::string::npos);
  EXPECT_NE(error_of("source: natnet\nplanes: []\n").find("planes"), std::string::npos);
}

}  // namespace
}  // namespace wingswarm::mocap
