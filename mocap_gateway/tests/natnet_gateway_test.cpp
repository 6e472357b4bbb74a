// The real wingswarm-mocap process against a test NatNet server on 127.0.0.1, read back through
// a DDS reader in this process: a known trajectory at 100 Hz comes out converted to the world
// frame, differentiated and stamped with the frames' own times; tracking loss and a server
// restart are published as invalid within 20 ms and recovered from.

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "gateway_test_support.hpp"

namespace wingswarm::mocap::testing {
namespace {

using core::StateQuality;
using std::chrono::duration;
constexpr core::AgentId kAlpha = 11;  // bound by rigid-body name (through MODELDEF)
constexpr core::AgentId kBravo = 12;  // bound by streaming id
constexpr double kDt = 0.01;

std::vector<TestBody> bodies() {
  Trajectory a;
  Trajectory b;
  b.phase = 2.0;
  b.center = {-4.0, 1.0, 2.0};
  b.omega = -1.5;
  Trajectory c;
  c.phase = 1.0;
  return {{1, "Alpha", a}, {2, "Bravo", b}, {3, "Unbound", c}};
}

std::string config(std::uint16_t port, bool multicast) {
  std::ostringstream o;
  o << "source: natnet\n"
    << "natnet: {server_address: 127.0.0.1, command_port: " << port
    << ", local_address: 127.0.0.1, multicast: " << (multicast ? "true" : "false")
    << ", keepalive_interval: 0.1, reconnect_timeout: 0.2}\n"
    << "axes: {up: y}\nframe_rate: 100\nsilence_periods: 1.2\n"
    << "dds: {domain_id: " << test_domain() << ", participant_name: mocap_test_gateway}\n"
    << "planes:\n  - {agent_id: " << kAlpha << ", rigid_body: Alpha}\n"
    << "  - {agent_id: " << kBravo << ", rigid_body_id: 2}\n";
  return o.str();
}

// Checks every valid sample of `agent` from `server` against the trajectory; returns how many.
std::size_t check_against_trajectory(const std::vector<Received>& samples, core::AgentId agent,
                                     const Trajectory& trajectory, const TestServerBase& server) {
  std::size_t checked = 0;
  std::optional<double> previous_yaw;
  for (const auto& r : samples) {
    const auto& s = r.state;
    if (s.agent_id != agent) continue;
    if (previous_yaw) {
      EXPECT_LT(std::abs(s.euler_zyx.z() - *previous_yaw), 0.5) << "yaw must be continuous";
    }
    previous_yaw = s.euler_zyx.z();
    if (s.quality != StateQuality::kValid) continue;
    const auto sent = server.frame(s.frame_number);
    if (!sent) continue;
    const double tau = sent->tau;
    // Position: the wire's floats, exactly, in W.
    EXPECT_LT((s.p_W - natnet_wire_position(trajectory, tau)).norm(), 1e-9)
        << "frame " << s.frame_number;
    // Velocity: the secant of consecutive frames; it equals v at the midpoint to O(dt^2).
    const Eigen::Vector3d secant =
        (natnet_wire_position(trajectory, tau) - natnet_wire_position(trajectory, tau - kDt)) / kDt;
    EXPECT_LT((s.v_W - secant).norm(), 1e-6) << "frame " << s.frame_number;
    EXPECT_LT((s.v_W - trajectory.v_W(tau - kDt / 2)).norm(), 5e-4) << "frame " << s.frame_number;
    EXPECT_LT((s.w_B - trajectory.w_B(tau - kDt / 2)).norm(), 2e-3) << "frame " << s.frame_number;
    const Eigen::Vector3d e = trajectory.euler(tau);
    EXPECT_NEAR(s.euler_zyx.x(), e.x(), 1e-5);
    EXPECT_NEAR(s.euler_zyx.y(), e.y(), 1e-5);
    EXPECT_NEAR(wrap(s.euler_zyx.z() - e.z()), 0.0, 1e-5);
    // Stamp: the frame's mid-exposure time on the swarm clock, not its (4 ms later) receipt.
    EXPECT_NEAR(s.stamp, sent->frame_time, 0.002) << "frame " << s.frame_number;
    ++checked;
  }
  return checked;
}

bool enough_valid(const std::vector<Received>& s, std::size_t n) {
  return count(s, kAlpha, StateQuality::kValid) >= n && count(s, kBravo, StateQuality::kValid) >= n;
}

void stream_known_trajectory(const natnet::Version& version) {
  // GIVEN a NatNet server streaming three bodies at 100 Hz (with junk packets in between)
  NatNetServerOptions options;
  options.version = version;
  NatNetTestServer server(options, bodies());
  StateRecorder recorder(test_domain());
  // WHEN the gateway process reads it in unicast mode
  GatewayProcess gateway(config(server.command_port(), false));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 150); }, 20.0))
      << "valid samples: " << count(recorder.samples(), kAlpha, StateQuality::kValid) << ", "
      << count(recorder.samples(), kBravo, StateQuality::kValid);
  EXPECT_EQ(gateway.stop(), 0) << "clean exit on SIGTERM";
  server.stop();
  // THEN every valid sample matches the trajectory: converted, differenced and stamped right
  const auto samples = recorder.samples();
  const auto b = bodies();
  EXPECT_GE(check_against_trajectory(samples, kAlpha, b[0].trajectory, server), 100u);
  EXPECT_GE(check_against_trajectory(samples, kBravo, b[1].trajectory, server), 100u);
  EXPECT_GE(server.keepalives(), 1u) << "unicast clients keep the server alive";
  // No sample was invalid except where the server itself paused (a loaded machine can
  // deschedule its thread for longer than the silence timeout).
  expect_invalid_only_after_server_pauses(samples, server, {{kAlpha, 1}, {kBravo, 2}});
}

TEST(NatNetGateway, KnownTrajectoryComesOutConvertedDifferencedAndStampedNatNet30) {
  stream_known_trajectory({3, 0, 0, 0});
}

TEST(NatNetGateway, KnownTrajectoryComesOutConvertedDifferencedAndStampedNatNet41) {
  stream_known_trajectory({4, 1, 0, 0});
}

// Loopback multicast needs a kernel that loops multicast on lo; skip (documented) if it cannot.
bool loopback_multicast_works(const std::string& group, std::uint16_t port) {
  try {
    UdpSocket rx(Endpoint{"0.0.0.0", port}, true);
    rx.join_multicast(group, "127.0.0.1");
    UdpSocket tx(Endpoint{"127.0.0.1", 0});
    tx.set_multicast_interface("127.0.0.1");
    const std::vector<std::uint8_t> ping{1, 2, 3};
    for (int attempt = 0; attempt < 20; ++attempt) {
      tx.send_to(ping, Endpoint{group, port});
      const std::array<int, 1> fds{rx.fd()};
      std::array<bool, 1> readable{};
      wait_readable(fds, 0.05, readable);
      std::vector<std::uint8_t> buffer(16);
      Endpoint from;
      bool truncated = false;
      if (readable[0] && rx.receive(buffer, from, truncated)) return true;
    }
  } catch (const std::exception&) {
  }
  return false;
}

TEST(NatNetGateway, MulticastStreamJoinsTheGroupAnnouncedInServerInfo) {
  // A free port for the data stream, announced to the gateway only through SERVERINFO.
  const std::uint16_t data_port = UdpSocket(Endpoint{"127.0.0.1", 0}).local_endpoint().port;
  const std::string group = "239.255.42.99";
  if (!loopback_multicast_works(group, data_port)) {
    GTEST_SKIP() << "multicast does not loop back on 127.0.0.1 here; unicast is tested above";
  }
  NatNetServerOptions options;
  options.version = {4, 0, 0, 0};
  options.multicast = true;
  options.multicast_group = group;
  options.data_port = data_port;
  NatNetTestServer server(options, bodies());
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(server.command_port(), true));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 100); }, 20.0));
  gateway.stop();
  server.stop();
  const auto b = bodies();
  EXPECT_GE(check_against_trajectory(recorder.samples(), kAlpha, b[0].trajectory, server), 50u);
}

TEST(NatNetGateway, TrackingLossIsInvalidWithin20msAndRecovers) {
  NatNetTestServer server({}, bodies());
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(server.command_port(), false));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));

  // WHEN Motive loses Alpha (params bit cleared, zero pose)
  server.set_tracked(1, false);
  ASSERT_TRUE(recorder.wait_for(
      [](const auto& s) { return count(s, kAlpha, StateQuality::kTrackingLost) >= 1; }, 5.0));
  // THEN the first invalid sample is the first untracked frame, published within 20 ms of it
  const auto samples = recorder.samples();
  const auto lost = std::find_if(samples.begin(), samples.end(), [](const Received& r) {
    return r.state.agent_id == kAlpha && r.state.quality == StateQuality::kTrackingLost;
  });
  const auto frames = server.frames();
  const auto first_untracked = std::find_if(frames.begin(), frames.end(),
                                            [](const SentFrame& f) { return !f.tracked.at(1); });
  ASSERT_NE(first_untracked, frames.end());
  EXPECT_EQ(lost->state.frame_number, first_untracked->frame_number);
  EXPECT_LT(duration<double>(lost->at - first_untracked->sent).count(), 0.020);
  EXPECT_NEAR(lost->state.stamp, first_untracked->frame_time, 0.002);
  EXPECT_FALSE(lost->state.valid());

  // Bravo is unaffected meanwhile.
  const std::size_t bravo_before = count(samples, kBravo, StateQuality::kValid);
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) { return count(s, kBravo, StateQuality::kValid) >= bravo_before + 10; }, 5.0));

  // WHEN Alpha is tracked again THEN it restarts with a first frame, then valid samples
  const std::size_t alpha_valid = count(recorder.samples(), kAlpha, StateQuality::kValid);
  server.set_tracked(1, true);
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) { return count(s, kAlpha, StateQuality::kValid) >= alpha_valid + 20; }, 5.0));
  // (The very first first-frame sample may predate DDS matching: look after the loss.)
  const auto after_loss = recorder.samples();
  EXPECT_TRUE(std::any_of(after_loss.begin(), after_loss.end(), [&](const Received& r) {
    return r.state.agent_id == kAlpha && r.state.quality == StateQuality::kFirstFrame &&
           r.state.frame_number > first_untracked->frame_number;
  }));
  gateway.stop();
  server.stop();
  EXPECT_GE(check_against_trajectory(recorder.samples(), kAlpha, bodies()[0].trajectory, server), 40u);
}

TEST(NatNetGateway, ServerRestartIsInvalidWithin20msAndRecoversAfterReconnect) {
  auto server = std::make_unique<NatNetTestServer>(NatNetServerOptions{}, bodies());
  const std::uint16_t port = server->command_port();
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(port, false));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));

  // WHEN the server dies
  server->stop();
  const SteadyTime last_sent = server->frames().back().sent;
  const double last_frame_time = server->frames().back().frame_time;
  auto invalid = [](const Received& r) {
    return r.state.quality == StateQuality::kStale || r.state.quality == StateQuality::kTrackingLost;
  };
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) {
        const core::AgentId agents[] = {kAlpha, kBravo};
        return std::all_of(std::begin(agents), std::end(agents), [&](core::AgentId a) {
          return std::any_of(s.begin(), s.end(), [&](const Received& r) {
            return r.state.agent_id == a && invalid(r) && r.at > last_sent;
          });
        });
      },
      5.0));
  // THEN both planes are invalid within 20 ms of the last frame
  for (core::AgentId agent : {kAlpha, kBravo}) {
    const auto samples = recorder.samples();
    const auto first = std::find_if(samples.begin(), samples.end(), [&](const Received& r) {
      return r.state.agent_id == agent && invalid(r) && r.at > last_sent;
    });
    ASSERT_NE(first, samples.end()) << agent;
    EXPECT_EQ(first->state.quality, StateQuality::kStale);
    EXPECT_LT(duration<double>(first->at - last_sent).count(), 0.020) << agent;
    EXPECT_LT(first->state.stamp - last_frame_time, 0.020) << agent;
  }

  // WHEN a new server (new clock, frame numbers from 0) starts on the same port
  const std::size_t before = recorder.samples().size();
  NatNetServerOptions same_port;
  same_port.command_port = port;
  server = std::make_unique<NatNetTestServer>(same_port, bodies());
  // THEN the gateway reconnects and publishes valid, correctly stamped states again
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) {
        std::size_t n = 0;
        for (std::size_t i = before; i < s.size(); ++i) n += s[i].state.quality == StateQuality::kValid;
        return n >= 60;
      },
      10.0));
  gateway.stop();
  server->stop();
  const auto all = recorder.samples();
  const std::vector<Received> after(all.begin() + static_cast<std::ptrdiff_t>(before), all.end());
  EXPECT_GE(check_against_trajectory(after, kAlpha, bodies()[0].trajectory, *server), 20u);
}


// A config with the natnet keys given (a YAML flow map's body), agents bound as above.
std::string config_with(const std::string& natnet) {
  std::ostringstream o;
  o << "source: natnet\nnatnet: {" << natnet << "}\n"
    << "axes: {up: y}\nframe_rate: 100\nsilence_periods: 1.2\n"
    << "dds: {domain_id: " << test_domain() << ", participant_name: mocap_test_gateway}\n"
    << "planes:\n  - {agent_id: " << kAlpha << ", rigid_body: Alpha}\n"
    << "  - {agent_id: " << kBravo << ", rigid_body_id: 2}\n";
  return o.str();
}

std::string log_path(const std::string& name) {
  return "/tmp/wingswarm_mocap_" + name + "_" + std::to_string(getpid()) + ".log";
}

TEST(NatNetGateway, ConnectCarriesTheSdkPayloadForTheConfiguredVersion) {
  // GIVEN a server that answers only a CONNECT with the SDK's 264-byte payload
  NatNetServerOptions options;
  options.require_hello = true;
  NatNetTestServer server(options, bodies());
  StateRecorder recorder(test_domain());
  // WHEN the gateway is configured for NatNet 4.1
  GatewayProcess gateway(config_with(
      "server_address: 127.0.0.1, command_port: " + std::to_string(server.command_port()) +
      ", local_address: 127.0.0.1, multicast: false, version: '4.1'"));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));
  gateway.stop();
  server.stop();
  // THEN the server got the layout the SDK sends, with that version, and streamed to it
  const auto hello = server.last_hello();
  ASSERT_TRUE(hello);
  EXPECT_EQ(hello->application_name, "NatNetLib");
  EXPECT_EQ(hello->natnet_version, (natnet::Version{4, 1, 0, 0}));
  EXPECT_EQ(hello->application_version, (natnet::Version{4, 1, 0, 0}));
}

TEST(NatNetGateway, AutoFindsTheServerByDiscoveryAndConnectsWithItsVersion) {
  // GIVEN a NatNet 4.0 server listening on every address (so that it hears broadcasts)
  NatNetServerOptions options;
  options.version = {4, 0, 0, 0};
  options.bind_any = true;
  NatNetTestServer server(options, bodies());
  {
    // Loopback broadcast must reach the server here, else there is nothing to test.
    UdpSocket probe(Endpoint{"127.0.0.1", 0});
    probe.enable_broadcast();
    if (!probe.send_to(natnet::encode_request(natnet::MessageId::kKeepAlive),
                       Endpoint{"127.255.255.255", server.command_port()})) {
      GTEST_SKIP() << "no broadcast on the loopback interface here";
    }
  }
  StateRecorder recorder(test_domain());
  // WHEN the gateway is told server_address: auto, broadcasting on the loopback network
  GatewayProcess gateway(config_with("server_address: auto, discovery_address: 127.255.255.255, "
                                     "command_port: " + std::to_string(server.command_port()) +
                                     ", local_address: 127.0.0.1, multicast: false"));
  // THEN it finds the server, connects with the version the server announced, and streams
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));
  gateway.stop();
  server.stop();
  EXPECT_GE(server.discoveries(), 1u);
  const auto hello = server.last_hello();
  ASSERT_TRUE(hello);
  EXPECT_EQ(hello->natnet_version, (natnet::Version{4, 0, 0, 0}));
  EXPECT_GE(check_against_trajectory(recorder.samples(), kAlpha, bodies()[0].trajectory, server),
            20u);
}

// Largest |stamp - frame time| over the valid samples of both planes after `after` [s].
double worst_stamp_error(const std::vector<Received>& samples, const TestServerBase& server,
                         double after) {
  double worst = 0.0;
  for (const auto& r : samples) {
    if (r.state.quality != StateQuality::kValid) continue;
    const auto sent = server.frame(r.state.frame_number);
    if (!sent || sent->tau < after) continue;
    worst = std::max(worst, std::abs(r.state.stamp - sent->frame_time));
  }
  return worst;
}

// Streams for `seconds` from a server whose clock runs 1000 ppm slow; returns the samples and
// the gateway's log.
std::pair<std::vector<Received>, std::string> drifting_stream(
    double echo_interval, const std::string& name, std::unique_ptr<NatNetTestServer>& server) {
  NatNetServerOptions options;
  options.clock_drift = -1e-3;
  options.send_junk = false;
  server = std::make_unique<NatNetTestServer>(options, bodies());
  StateRecorder recorder(test_domain());
  const std::string log = log_path(name);
  GatewayProcess gateway(
      config_with("server_address: 127.0.0.1, command_port: " +
                  std::to_string(server->command_port()) +
                  ", local_address: 127.0.0.1, multicast: false, echo_interval: " +
                  std::to_string(echo_interval)),
      log);
  recorder.wait_for([](const auto& s) { return enough_valid(s, 600); }, 20.0);
  gateway.stop();
  server->stop();
  const std::string text = read_text(log);
  std::remove(log.c_str());
  return {recorder.samples(), text};
}

TEST(NatNetGateway, EchoKeepsStampsRightOnASlowServerClockAndReportsItsDrift) {
  // GIVEN a server whose clock runs 1 ms per second slow, for 6 s
  // WHEN the gateway measures it by echo (every 0.25 s)
  std::unique_ptr<NatNetTestServer> server;
  const auto [samples, log] = drifting_stream(0.25, "echo", server);
  // THEN every stamp from the third second on is within 2 ms of the frame's true time
  const double worst = worst_stamp_error(samples, *server, 2.0);
  EXPECT_LT(worst, 0.002) << "worst stamp error " << worst;
  // ... and the summary reports the server clock's drift, about -1000 ppm
  const auto at = log.rfind("server clock drift ");
  ASSERT_NE(at, std::string::npos) << log;
  const double ppm = std::stod(log.substr(at + std::string("server clock drift ").size()));
  EXPECT_NEAR(ppm, -1000.0, 100.0) << log.substr(at, 80);
  std::printf("echo: worst stamp error %.3f ms, server clock drift reported %+.1f ppm\n",
              worst * 1e3, ppm);
}

TEST(NatNetGateway, WithoutEchoASlowServerClockMovesTheStamps) {
  // The same stream with the echo off: receipt times alone cannot follow a slow server clock
  // faster than the mapping's creep, so the stamps fall behind (this is what the echo fixes).
  std::unique_ptr<NatNetTestServer> server;
  const auto [samples, log] = drifting_stream(0.0, "noecho", server);
  const double worst = worst_stamp_error(samples, *server, 2.0);
  EXPECT_GT(worst, 0.002) << log;
  std::printf("no echo: worst stamp error %.3f ms\n", worst * 1e3);
}

TEST(NatNetGateway, AServerThatAnswersButDoesNotStreamIsOneLineAndNoRestarts) {
  // GIVEN a server that answers CONNECT but sends no frame (streaming off in Motive)
  NatNetServerOptions options;
  options.stream = false;
  NatNetTestServer server(options, bodies());
  const std::string log = log_path("silent");
  GatewayProcess gateway(config_with("server_address: 127.0.0.1, command_port: " +
                                     std::to_string(server.command_port()) +
                                     ", local_address: 127.0.0.1, multicast: false, "
                                     "reconnect_timeout: 0.2"),
                         log);
  // WHEN it runs for 2 s (ten reconnect timeouts: a CONNECT each)
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the test's duration
  }
  EXPECT_EQ(gateway.stop(), 0);
  server.stop();
  const std::string text = read_text(log);
  std::remove(log.c_str());
  // THEN one line says so, the server line is printed once, and restarts stay at 1
  EXPECT_EQ(count_lines(text, "answers but sends no frames"), 1u) << text;
  EXPECT_EQ(count_lines(text, "natnet: server '"), 1u) << text;
  EXPECT_EQ(count_lines(text, "reconnecting"), 0u) << text;
  EXPECT_NE(text.find("restarts 1 "), std::string::npos) << text;
}

TEST(NatNetGateway, ABindFailureNamesTheConfigKey) {
  // 192.0.2.1 (TEST-NET-1) is an address of no machine here.
  const std::string log = log_path("bind");
  GatewayProcess gateway(config_with("server_address: 127.0.0.1, local_address: 192.0.2.1"), log);
  EXPECT_EQ(gateway.wait_exit(10.0), 1) << read_text(log);
  const std::string text = read_text(log);
  std::remove(log.c_str());
  EXPECT_NE(text.find("natnet.local_address"), std::string::npos) << text;
  EXPECT_NE(text.find("192.0.2.1"), std::string::npos) << text;
}
}  // namespace
}  // namespace wingswarm::mocap::testing
