// The real wingswarm-mocap process against a test VRPN server (TCP, 127.0.0.1), read back
// through a DDS reader: reports written one per write, several per write and split across
// writes, with descriptions and other message types between them, come out converted,
// differenced and stamped with the header time; silence of one body and a server restart are
// published as invalid within 20 ms and recovered from.

#include <gtest/gtest.h>

#include <cmath>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <sstream>
#include <thread>

#include "gateway_test_support.hpp"

namespace wingswarm::mocap::testing {
namespace {

using core::StateQuality;
using std::chrono::duration;
constexpr core::AgentId kAlpha = 21;
constexpr core::AgentId kBravo = 22;
constexpr double kDt = 0.01;

std::vector<TestBody> bodies() {
  Trajectory a;
  Trajectory b;
  b.phase = -1.0;
  b.center = {2.0, 5.0, 1.0};
  b.omega = 1.2;
  return {{1, "Alpha", a}, {2, "Bravo", b}, {3, "Unbound", Trajectory{}}};
}

std::string config(std::uint16_t port) {
  std::ostringstream o;
  o << "source: vrpn\n"
    << "vrpn: {server_address: 127.0.0.1, port: " << port
    << ", reconnect_interval: 0.05, connect_timeout: 0.5, idle_timeout: 1.0}\n"
    << "axes: {up: y}\nframe_rate: 100\nsilence_periods: 1.2\n"
    << "dds: {domain_id: " << test_domain() << ", participant_name: mocap_test_gateway}\n"
    << "planes:\n  - {agent_id: " << kAlpha << ", rigid_body: Alpha@127.0.0.1}\n"
    << "  - {agent_id: " << kBravo << ", rigid_body: Bravo}\n";
  return o.str();
}

// VRPN carries doubles: the conversion to W is exact.
Eigen::Vector3d wire_position(const Trajectory& t, double tau) {
  const Eigen::Vector3d m = to_motive(t.p_W(tau));
  return {m.x(), -m.z(), m.y()};
}

std::size_t check_against_trajectory(const std::vector<Received>& samples, core::AgentId agent,
                                     const TestServerBase& server) {
  const Trajectory& trajectory = agent == kAlpha ? bodies()[0].trajectory : bodies()[1].trajectory;
  const double start = server.start_time();
  std::size_t checked = 0;
  std::optional<double> previous_yaw;
  for (const auto& r : samples) {
    const auto& s = r.state;
    if (s.agent_id != agent) continue;
    if (previous_yaw) {
      EXPECT_LT(std::abs(s.euler_zyx.z() - *previous_yaw), 0.5);
    }
    previous_yaw = s.euler_zyx.z();
    if (s.quality != StateQuality::kValid) continue;
    // VRPN stamps are the header's frame time (microseconds): recover the frame from it.
    const double tau = std::round((s.stamp - start) / kDt) * kDt;
    if (tau < kDt) continue;
    EXPECT_NEAR(s.stamp, start + tau, 2e-6) << "stamp is the header time";
    EXPECT_LT((s.p_W - wire_position(trajectory, tau)).norm(), 1e-9) << "tau " << tau;
    // Header times carry microseconds, so dt is 0.01 s to within 1 us.
    EXPECT_LT((s.v_W - trajectory.v_W(tau - kDt / 2)).norm(), 2e-3) << "tau " << tau;
    EXPECT_LT((s.w_B - trajectory.w_B(tau - kDt / 2)).norm(), 2e-3) << "tau " << tau;
    const Eigen::Vector3d e = trajectory.euler(tau);
    EXPECT_NEAR(s.euler_zyx.x(), e.x(), 1e-9);
    EXPECT_NEAR(s.euler_zyx.y(), e.y(), 1e-9);
    EXPECT_NEAR(wrap(s.euler_zyx.z() - e.z()), 0.0, 1e-9);
    ++checked;
  }
  return checked;
}

bool enough_valid(const std::vector<Received>& s, std::size_t n) {
  return count(s, kAlpha, StateQuality::kValid) >= n && count(s, kBravo, StateQuality::kValid) >= n;
}

TEST(VrpnGateway, KnownTrajectoryComesOutConvertedDifferencedAndStampedWhateverTheWritePattern) {
  VrpnTestServer server({}, bodies());
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(server.port()));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 150); }, 20.0))
      << count(recorder.samples(), kAlpha, StateQuality::kValid) << ", "
      << count(recorder.samples(), kBravo, StateQuality::kValid);
  EXPECT_EQ(gateway.stop(), 0);
  server.stop();
  const auto samples = recorder.samples();
  EXPECT_GE(check_against_trajectory(samples, kAlpha, server), 100u);
  EXPECT_GE(check_against_trajectory(samples, kBravo, server), 100u);
  EXPECT_EQ(server.connections(), 1u);
  expect_invalid_only_after_server_pauses(samples, server, {{kAlpha, 1}, {kBravo, 2}});
}

TEST(VrpnGateway, ABodysSilenceIsTrackingLossWithin20msAndItRecovers) {
  VrpnTestServer server({}, bodies());
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(server.port()));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));
  // WHEN the server stops sending Bravo (VRPN's only sign of a lost body)
  server.set_tracked(2, false);
  ASSERT_TRUE(recorder.wait_for(
      [](const auto& s) { return count(s, kBravo, StateQuality::kTrackingLost) >= 1; }, 5.0));
  const auto frames = server.frames();
  const auto first_silent = std::find_if(frames.begin(), frames.end(),
                                         [](const SentFrame& f) { return !f.tracked.at(2); });
  ASSERT_NE(first_silent, frames.begin());
  const SteadyTime last_report = std::prev(first_silent)->sent;
  const auto samples = recorder.samples();
  const auto lost = std::find_if(samples.begin(), samples.end(), [](const Received& r) {
    return r.state.agent_id == kBravo && r.state.quality == StateQuality::kTrackingLost;
  });
  // THEN Bravo is invalid within 20 ms of its last report, while Alpha streams on
  EXPECT_LT(duration<double>(lost->at - last_report).count(), 0.020);
  const std::size_t alpha_before = count(samples, kAlpha, StateQuality::kValid);
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) { return count(s, kAlpha, StateQuality::kValid) >= alpha_before + 10; }, 5.0));
  EXPECT_EQ(count(recorder.samples(), kAlpha, StateQuality::kTrackingLost), 0u);
  // WHEN Bravo comes back THEN a first frame, then valid samples
  const std::size_t bravo_valid = count(recorder.samples(), kBravo, StateQuality::kValid);
  server.set_tracked(2, true);
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) { return count(s, kBravo, StateQuality::kValid) >= bravo_valid + 20; }, 5.0));
  const auto after_loss = recorder.samples();
  EXPECT_TRUE(std::any_of(after_loss.begin(), after_loss.end(), [&](const Received& r) {
    return r.state.agent_id == kBravo && r.state.quality == StateQuality::kFirstFrame &&
           r.at > lost->at;
  }));
  gateway.stop();
  server.stop();
  EXPECT_GE(check_against_trajectory(recorder.samples(), kBravo, server), 40u);
}

TEST(VrpnGateway, ServerRestartIsInvalidWithin20msAndRecoversAfterReconnect) {
  auto server = std::make_unique<VrpnTestServer>(VrpnServerOptions{}, bodies());
  const std::uint16_t port = server->port();
  StateRecorder recorder(test_domain());
  GatewayProcess gateway(config(port));
  ASSERT_TRUE(recorder.wait_for([](const auto& s) { return enough_valid(s, 30); }, 20.0));

  server->stop();  // closes the connection and the listener
  const SteadyTime last_sent = server->frames().back().sent;
  auto invalid_after = [&](const Received& r, core::AgentId agent) {
    return r.state.agent_id == agent && !r.state.valid() &&
           r.state.quality != StateQuality::kFirstFrame && r.at > last_sent;
  };
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) {
        return std::any_of(s.begin(), s.end(), [&](const Received& r) { return invalid_after(r, kAlpha); }) &&
               std::any_of(s.begin(), s.end(), [&](const Received& r) { return invalid_after(r, kBravo); });
      },
      5.0));
  for (core::AgentId agent : {kAlpha, kBravo}) {
    const auto samples = recorder.samples();
    const auto first = std::find_if(samples.begin(), samples.end(),
                                    [&](const Received& r) { return invalid_after(r, agent); });
    EXPECT_EQ(first->state.quality, StateQuality::kStale);
    EXPECT_LT(duration<double>(first->at - last_sent).count(), 0.020) << agent;
  }

  const std::size_t before = recorder.samples().size();
  VrpnServerOptions same_port;
  same_port.port = port;
  server = std::make_unique<VrpnTestServer>(same_port, bodies());
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) {
        std::size_t n = 0;
        for (std::size_t i = before; i < s.size(); ++i) n += s[i].state.quality == StateQuality::kValid;
        return n >= 60;
      },
      10.0));
  EXPECT_EQ(server->connections(), 1u);
  gateway.stop();
  server->stop();
  const auto all = recorder.samples();
  const std::vector<Received> after(all.begin() + static_cast<std::ptrdiff_t>(before), all.end());
  EXPECT_GE(check_against_trajectory(after, kAlpha, *server), 20u);
}


// Runs the gateway against `port` for `seconds` with a 0.5 s stats line; returns its log.
std::string run_against(std::uint16_t port, double seconds, const std::string& name) {
  const std::string log =
      "/tmp/wingswarm_vrpn_" + name + "_" + std::to_string(getpid()) + ".log";
  GatewayProcess gateway(config(port), log, 0.5);
  const auto until = std::chrono::steady_clock::now() + duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the test's duration
  }
  EXPECT_EQ(gateway.stop(), 0);
  const std::string text = read_text(log);
  std::remove(log.c_str());
  return text;
}

// The last number after `key` in `text` (-1 if none).
long last_count(const std::string& text, const std::string& key) {
  const auto at = text.rfind(key);
  return at == std::string::npos ? -1 : std::stol(text.substr(at + key.size()));
}

TEST(VrpnGateway, ARefusedConnectionIsLoggedOnceWithItsReasonAndCounted) {
  // GIVEN a port nothing listens on (bound, never listening, so that no one else takes it)
  const FileDescriptor holder(::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0));
  sockaddr_in a = Endpoint{"127.0.0.1", 0}.to_sockaddr();
  ASSERT_EQ(::bind(holder.get(), reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);  // NOLINT
  const std::uint16_t port = bound_port(holder.get());
  // WHEN the gateway tries it for 1.5 s (an attempt every 0.05 s)
  const std::string text = run_against(port, 1.5, "refused");
  // THEN one line says why, and the stats line counts every attempt
  EXPECT_EQ(count_lines(text, "cannot connect"), 1u) << text;
  EXPECT_NE(text.find("Connection refused"), std::string::npos) << text;
  EXPECT_GE(last_count(text, "failed connects "), 10) << text;
  EXPECT_EQ(last_count(text, "bad cookies "), 0) << text;
}

TEST(VrpnGateway, APeerWithTheWrongCookieIsNamedAndCounted) {
  // GIVEN a TCP server that answers with something else than a VRPN cookie
  FileDescriptor listener = listen_tcp(Endpoint{"127.0.0.1", 0});
  const std::uint16_t port = bound_port(listener.get());
  std::atomic<bool> stop{false};
  std::atomic<int> served{0};
  std::thread server([&] {
    while (!stop.load()) {
      pollfd p{listener.get(), POLLIN, 0};
      if (::poll(&p, 1, 20) != 1) continue;
      FileDescriptor c(::accept4(listener.get(), nullptr, nullptr, SOCK_CLOEXEC));
      const std::string wrong = "SSH-2.0-OpenSSH_9.2p1 Debian-2\r\n";
      write_all(c.get(), std::span(reinterpret_cast<const std::uint8_t*>(wrong.data()),  // NOLINT
                                   wrong.size()), 1.0);
      ++served;
    }
  });
  const std::string text = run_against(port, 1.5, "cookie");
  stop.store(true);
  server.join();
  // THEN the log names the reason in words, once, and the stats line counts each
  EXPECT_EQ(count_lines(text, "closing the connection"), 1u) << text;
  EXPECT_NE(text.find(": bad cookie (the peer is no VRPN server"), std::string::npos) << text;
  EXPECT_GE(last_count(text, "bad cookies "), 3) << text;
  EXPECT_GE(served.load(), 3);
}
}  // namespace
}  // namespace wingswarm::mocap::testing
