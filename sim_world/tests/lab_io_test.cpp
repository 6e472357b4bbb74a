// The simulated lab's devices on real sockets and ptys: the Motive server answers as the NatNet
// client expects (parsed back with the gateway's own parser), the relay decodes what an
// rc_gateway would write (its own encoder) and answers it, and bad input is dropped and counted.

#include "lab_io.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "natnet_protocol.hpp"
#include "rc_shared/rc_frame.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/yaml_config.hpp"
#include "wingswarm/rc/gateway_settings.hpp"

namespace wingswarm::sim {
namespace {

namespace fs = std::filesystem;
namespace natnet = mocap::natnet;

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("wingswarm_lab_io_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A datagram back at the client within 1 s, split; false if none came. The server is not
// threaded: it is polled meanwhile.
bool exchange(MotiveServer& server, mocap::UdpSocket& client, std::vector<std::uint8_t>* bytes,
              natnet::Packet* p) {
  for (int i = 0; i < 200; ++i) {
    server.poll();
    bytes->assign(70000, 0);
    mocap::Endpoint from;
    bool truncated = false;
    if (const auto n = client.receive(*bytes, from, truncated)) {
      bytes->resize(*n);
      return natnet::split_packet(*bytes, *p) == natnet::ParseError::kNone;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

double now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

TEST(MotiveServer, AnswersConnectModelDefinitionsAndEchoAndStreamsYUpFramesToItsClients) {
  // GIVEN a server of two bodies on a free port and a client socket
  LabSettings::NatNet s;
  s.command_port = 0;
  MotiveServer server(s, {{"Plane1", 1, -1, {}}, {"Plane2", 2, -1, {}}}, now);
  mocap::UdpSocket client(mocap::Endpoint{"127.0.0.1", 0});
  const mocap::Endpoint to{"127.0.0.1", server.command_port()};
  std::vector<std::uint8_t> bytes;
  natnet::Packet p;
  // WHEN the client connects (a bare CONNECT) THEN SERVERINFO gives the version and clock
  ASSERT_TRUE(client.send_to(natnet::encode_request(natnet::MessageId::kConnect), to));
  ASSERT_TRUE(exchange(server, client, &bytes, &p));
  ASSERT_EQ(p.id, static_cast<std::uint16_t>(natnet::MessageId::kServerInfo));
  natnet::ServerInfo info;
  ASSERT_EQ(natnet::parse_server_info(p.payload, info), natnet::ParseError::kNone);
  EXPECT_EQ(info.natnet_version, s.version);
  EXPECT_EQ(info.clock_frequency, s.clock_frequency);
  EXPECT_FALSE(info.multicast);
  // AND the model definitions name both bodies
  ASSERT_TRUE(client.send_to(natnet::encode_request(natnet::MessageId::kRequestModelDef), to));
  ASSERT_TRUE(exchange(server, client, &bytes, &p));
  natnet::ModelDefinitions defs;
  ASSERT_EQ(natnet::parse_model_definitions(p.payload, s.version, defs), natnet::ParseError::kNone);
  ASSERT_EQ(defs.rigid_bodies.size(), 2u);
  EXPECT_EQ(defs.rigid_bodies[1].name, "Plane2");
  // AND an echo request comes back with its value and the server clock
  ASSERT_TRUE(client.send_to(natnet::encode_echo_request(42), to));
  ASSERT_TRUE(exchange(server, client, &bytes, &p));
  natnet::EchoResponse echo;
  ASSERT_EQ(natnet::parse_echo_response(p.payload, echo), natnet::ParseError::kNone);
  EXPECT_EQ(echo.request, 42u);
  EXPECT_LT(static_cast<double>(echo.server_ticks) / static_cast<double>(s.clock_frequency), 5.0);
  // AND a frame reaches the client, the pose in Motive's Y-up axes
  const Eigen::Vector3d p_W(1.0, 2.0, 3.0);
  const Eigen::Matrix3d R_WB = core::rotation_matrix(Eigen::Vector3d(0.1, -0.2, 0.3));
  const double t_true = now();
  server.send_frame(
      t_true, {motive_rigid_body(1, p_W, R_WB, true), motive_rigid_body(2, p_W, R_WB, false)});
  ASSERT_TRUE(exchange(server, client, &bytes, &p));
  natnet::FrameOfData frame;
  ASSERT_EQ(natnet::parse_frame_of_data(p.payload, s.version, frame), natnet::ParseError::kNone);
  ASSERT_EQ(frame.rigid_bodies.size(), 2u);
  const auto& b = frame.rigid_bodies[0];
  EXPECT_TRUE(b.tracking_valid());
  EXPECT_FLOAT_EQ(b.position[0], 1.0F);   // x_M = x_W
  EXPECT_FLOAT_EQ(b.position[1], 3.0F);   // y_M = z_W (up)
  EXPECT_FLOAT_EQ(b.position[2], -2.0F);  // z_M = -y_W
  EXPECT_FALSE(frame.rigid_bodies[1].tracking_valid());
  EXPECT_NEAR(
      static_cast<double>(frame.camera_mid_exposure) / static_cast<double>(s.clock_frequency),
      server.server_time(t_true), 1e-6);
  // AND the attitude is R_MW R_WB R_WM
  Eigen::Matrix3d R_MW;
  R_MW << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Eigen::Quaterniond q(b.quaternion[3], b.quaternion[0], b.quaternion[1], b.quaternion[2]);
  EXPECT_LT((q.toRotationMatrix() - R_MW * R_WB * R_MW.transpose()).norm(), 1e-6);
  // AND junk is dropped and counted, not answered
  const std::vector<std::uint8_t> junk = {7, 0, 200, 0, 1, 2};
  ASSERT_TRUE(client.send_to(junk, to));
  for (int i = 0; i < 20 && server.counters().malformed == 0; ++i) {
    server.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(server.counters().malformed, 1u);
  // AND after a restart the frame counter starts again at 0
  server.restart();
  EXPECT_EQ(server.send_frame(now(), {}), 0);
}

TEST(RelayLink, DecodesTheGatewaysFramesAnswersThemAndFliesTheInverseCalibration) {
  // GIVEN plane 1's relay of the lab-sim set, linked on a pty
  const fs::path dir = temp_dir("relay");
  const rc::GatewaySettings g =
      rc::load_gateway_settings(WINGSWARM_LAB_SIM_DIR "/rc_gateway_1.yaml");
  RelayLink relay(1, (dir / "plane1").string(), g.calibration, g.policy());
  ASSERT_TRUE(fs::is_symlink(dir / "plane1"));
  const int fd = ::open((dir / "plane1").c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  const rc::ChannelMap& map = relay.channel_map();
  core::ActuatorCommand c;
  c.aileron = 0.2;
  c.elevator = -0.3;
  c.rudder = 0.1;
  c.throttle = 0.6;
  std::uint32_t t_us = 1000;
  const auto send = [&](bool armed) {
    c.armed = armed;
    const auto pulses = map.map(c);
    ASSERT_TRUE(pulses);
    std::uint8_t frame[rc::kMspMaxFrameSize];
    const std::size_t n = rc::encode_set_raw_rc(pulses->data(), map.count(), frame, sizeof frame);
    ASSERT_EQ(::write(fd, frame, n), static_cast<ssize_t>(n));
    t_us += 20000;
    // A pty hands bytes over asynchronously: poll until the frame is in (at most 1 s).
    const std::uint32_t before = relay.stats().frames_applied;
    for (int i = 0; i < 1000 && relay.stats().frames_applied == before; ++i) {
      relay.poll(t_us);
      if (relay.stats().frames_applied == before) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
  };
  // WHEN the gateway sends a disarmed frame, then armed ones
  send(false);
  EXPECT_EQ(relay.state(), rc::LinkState::kDisarmed);
  for (int i = 0; i < 5; ++i) send(true);
  // THEN the relay arms and its output means the command
  EXPECT_EQ(relay.state(), rc::LinkState::kArmed);
  EXPECT_TRUE(relay.ever_armed());
  const core::ActuatorCommand out = relay.output();
  EXPECT_NEAR(out.aileron, c.aileron, 2e-3);
  EXPECT_NEAR(out.elevator, c.elevator, 2e-3);  // a reversed servo, undone
  EXPECT_NEAR(out.rudder, c.rudder, 2e-3);
  EXPECT_NEAR(out.throttle, c.throttle, 2e-3);
  // AND it answered every frame with the empty reply
  std::uint8_t ack[256];
  ssize_t n = 0;
  for (int i = 0; i < 1000 && n < 6 * static_cast<ssize_t>(rc::kMspOverhead); ++i) {
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, 1) == 1) {
      const ssize_t k = ::read(fd, ack + n, sizeof ack - static_cast<std::size_t>(n));
      if (k > 0) n += k;
    }
  }
  EXPECT_EQ(n, 6 * static_cast<ssize_t>(rc::kMspOverhead));
  EXPECT_EQ(relay.stats().acks_sent, 6u);
  // AND garbage is counted, not applied
  const std::uint8_t junk[] = {'$', 'X', '<', 0, 200, 0, 99, 0, 1, 2, 3};
  ASSERT_EQ(::write(fd, junk, sizeof junk), static_cast<ssize_t>(sizeof junk));
  t_us += 1000;
  for (int i = 0;
       i < 1000 && relay.decoder_stats().garbage_bytes + relay.decoder_stats().bad_headers +
                           relay.decoder_stats().rejected + relay.decoder_stats().crc_errors +
                           relay.decoder_stats().oversize ==
                       0;
       ++i) {
    relay.poll(t_us);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(relay.stats().frames_applied, 6u);
  // AND with no frame it holds after 100 ms and fails safe after 300 ms: throttle off
  relay.poll(t_us += 150000);
  EXPECT_EQ(relay.state(), rc::LinkState::kHold);
  relay.poll(t_us += 200000);
  EXPECT_EQ(relay.state(), rc::LinkState::kFailsafe);
  EXPECT_EQ(relay.output().throttle, 0.0);
  EXPECT_NEAR(relay.output().elevator, -0.05, 2e-3);  // the calibration's glide trim
  ::close(fd);
  // AND a closed line stays closed, with the relay failed safe
  relay.close();
  EXPECT_FALSE(relay.open());
  relay.poll(t_us += 1000);
  EXPECT_EQ(relay.state(), rc::LinkState::kFailsafe);
  fs::remove_all(dir);
}

TEST(LabSettings, BadFilesNameTheKeyAndValue) {
  const fs::path dir = temp_dir("settings");
  const auto load_text = [&](const std::string& text) {
    std::ofstream(dir / "lab.yaml") << text;
    return load_lab_settings((dir / "lab.yaml").string());
  };
  std::ofstream(dir / "rc.yaml") << "agent_id: 1\n";
  EXPECT_EQ(load_text("relays: [{plane: 1, rc_gateway: rc.yaml}]\n").relays.size(), 1u);
  const auto fails = [&](const std::string& text, const std::string& needle) {
    try {
      load_text(text);
      ADD_FAILURE() << "no error for " << text;
    } catch (const core::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  fails("relays: []\n", "relays");
  fails("relays: [{plane: 1, rc_gateway: missing.yaml}]\n", "rc_gateway");
  fails("relays: [{plane: 1, rc_gateway: rc.yaml}, {plane: 1, rc_gateway: rc.yaml}]\n", "plane");
  fails("natnet: {version: \"2.9\"}\nrelays: [{plane: 1, rc_gateway: rc.yaml}]\n", "version");
  fails("natnet: {multicast_group: 10.0.0.1}\nrelays: [{plane: 1, rc_gateway: rc.yaml}]\n",
        "multicast_group");
  fails("natnet: {command_port: 70000}\nrelays: [{plane: 1, rc_gateway: rc.yaml}]\n",
        "command_port");
  fails("relay: []\n", "relay");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wingswarm::sim
