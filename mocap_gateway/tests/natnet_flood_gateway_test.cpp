// A corrupted frame must never become a valid pose. The real wingswarm-mocap process reads a test
// NatNet 3.0 server streaming two known trajectories at 100 Hz while 2000 bad datagrams reach its
// socket from the server's address (random bytes, truncated frames, lying lengths, other
// message ids, byte flips of the stream's own frames and of the frame recorded from Motive).
// Every sample it publishes is checked: a pose claimed valid must be the pose of a frame the
// server sent, with that frame's stamp and a velocity differenced from earlier frames it sent.

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <thread>

#include "gateway_test_support.hpp"

namespace wingswarm::mocap::testing {
namespace {

using core::StateQuality;
using Bytes = std::vector<std::uint8_t>;
constexpr core::AgentId kAlpha = 21;  // rigid body 1
constexpr core::AgentId kBravo = 22;  // rigid body 2, as in the frame recorded from Motive
constexpr double kDt = 0.01;
constexpr int kFloodDatagrams = 2000;
constexpr std::uint64_t kSeed = 25;

std::vector<TestBody> bodies() {
  Trajectory a;
  Trajectory b;
  b.phase = 2.0;
  b.center = {-2.0, 1.0, 2.0};
  b.omega = -1.5;
  return {{1, "Alpha", a}, {2, "Bravo", b}};
}

Bytes recorded_frame() {
  std::ifstream in(std::string(WINGSWARM_MOCAP_TEST_DATA) + "/mocapframe_packet_v3.bin",
                   std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

enum Kind { kRandom, kTruncated, kWrongLength, kOtherId, kFlippedStream, kFlippedRecorded, kKinds };
const char* const kKindNames[kKinds] = {"random",
                                        "truncated",
                                        "wrong length",
                                        "other id",
                                        "byte flips of stream frames",
                                        "byte flips of the recorded frame"};

Bytes random_bytes(std::mt19937_64& rng, std::size_t n) {
  Bytes b(n);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng());
  return b;
}

Bytes flipped(std::mt19937_64& rng, Bytes b) {
  // 1 to 3 bytes XORed with a non-zero value, anywhere after the header (a header flip is a
  // wrong length or another id, counted above).
  const int flips = 1 + static_cast<int>(rng() % 3);
  for (int i = 0; i < flips; ++i) {
    const std::size_t at = natnet::kHeaderBytes + rng() % (b.size() - natnet::kHeaderBytes);
    b[at] ^= static_cast<std::uint8_t>(1 + rng() % 255);
  }
  return b;
}

Bytes bad_datagram(std::mt19937_64& rng, Kind kind, const Bytes& stream_frame,
                   const Bytes& recorded) {
  const Bytes& real = rng() % 2 == 0 ? stream_frame : recorded;
  switch (kind) {
    case kRandom:
      return random_bytes(rng, 1 + rng() % 1400);
    case kTruncated:
      return Bytes(real.begin(), real.begin() + static_cast<std::ptrdiff_t>(rng() % real.size()));
    case kWrongLength: {
      Bytes b = real;
      std::uint16_t size = 0;
      do {
        size = static_cast<std::uint16_t>(rng());
      } while (size == b.size() - natnet::kHeaderBytes);
      b[2] = static_cast<std::uint8_t>(size & 0xFFU);
      b[3] = static_cast<std::uint8_t>(size >> 8U);
      return b;
    }
    case kOtherId: {
      const std::uint16_t ids[] = {0, 1,  2,  3,  4,  5,  6,   8,
                                   9, 10, 11, 12, 13, 14, 100, static_cast<std::uint16_t>(rng())};
      const std::uint16_t id = ids[rng() % std::size(ids)];
      // Payloads of the right size for the ids the gateway reads: they parse.
      const std::size_t n = id == 1    ? natnet::kServerInfoBytes
                            : id == 13 ? natnet::kEchoResponseBytes
                                       : rng() % 300;
      Bytes b = random_bytes(rng, natnet::kHeaderBytes + n);
      b[0] = static_cast<std::uint8_t>(id & 0xFFU);
      b[1] = static_cast<std::uint8_t>(id >> 8U);
      b[2] = static_cast<std::uint8_t>(n & 0xFFU);
      b[3] = static_cast<std::uint8_t>(n >> 8U);
      return b;
    }
    case kFlippedStream:
      return flipped(rng, stream_frame);
    case kFlippedRecorded:
      return flipped(rng, recorded);
    case kKinds:
      break;
  }
  return {};
}

std::string config(std::uint16_t port) {
  std::ostringstream o;
  o << "source: natnet\n"
    << "natnet: {server_address: 127.0.0.1, command_port: " << port
    << ", local_address: 127.0.0.1, multicast: false, version: '3.0', keepalive_interval: 0.1,"
    << " reconnect_timeout: 0.2}\n"
    << "axes: {up: y}\nframe_rate: 100\nsilence_periods: 1.5\n"
    << "dds: {domain_id: " << test_domain() << ", participant_name: mocap_flood_gateway}\n"
    << "planes:\n  - {agent_id: " << kAlpha << ", rigid_body_id: 1}\n"
    << "  - {agent_id: " << kBravo << ", rigid_body_id: 2}\n";
  return o.str();
}

// Why a published sample is wrong ("" if it is right).
std::string wrong(const Received& r, const Trajectory& trajectory, const TestServerBase& server) {
  const auto& s = r.state;
  const auto sent = server.frame(s.frame_number);
  if (!sent) return "frame number the server never sent";
  const double tau = sent->tau;
  if ((s.p_W - natnet_wire_position(trajectory, tau)).norm() > 1e-6) return "position";
  const Eigen::Vector3d e = trajectory.euler(tau);
  if (std::abs(s.euler_zyx.x() - e.x()) > 1e-5 || std::abs(s.euler_zyx.y() - e.y()) > 1e-5 ||
      std::abs(wrap(s.euler_zyx.z() - e.z())) > 1e-5) {
    return "attitude";
  }
  if (std::abs(s.stamp - sent->frame_time) > 0.002) return "stamp";
  if (s.quality == StateQuality::kFirstFrame) {
    return s.v_W.norm() == 0.0 && s.w_B.norm() == 0.0 ? "" : "first frame with a velocity";
  }
  // A secant to one of the frames before (a frame dropped on the way spans two periods).
  for (int j = 1; j <= 5; ++j) {
    const Eigen::Vector3d secant =
        (natnet_wire_position(trajectory, tau) - natnet_wire_position(trajectory, tau - j * kDt)) /
        (j * kDt);
    if ((s.v_W - secant).norm() < 1e-4 &&
        (s.w_B - trajectory.w_B(tau - j * kDt / 2)).norm() < 3e-3) {
      return "";
    }
  }
  return "velocity or body rates";
}

TEST(NatNetFlood, NoCorruptedDatagramBecomesAPublishedPose) {
  // GIVEN a NatNet 3.0 server streaming two bodies, and the gateway publishing both
  NatNetServerOptions options;
  options.version = {3, 0, 0, 0};
  options.send_junk = false;
  NatNetTestServer server(options, bodies());
  StateRecorder recorder(test_domain());
  const std::string log = "/tmp/wingswarm_mocap_flood_" + std::to_string(getpid()) + ".log";
  GatewayProcess gateway(config(server.command_port()), log);
  ASSERT_TRUE(recorder.wait_for(
      [](const auto& s) {
        return count(s, kAlpha, StateQuality::kValid) >= 50 &&
               count(s, kBravo, StateQuality::kValid) >= 50;
      },
      20.0));
  ASSERT_FALSE(server.client_endpoints().empty());
  const Endpoint target = server.client_endpoints().front();

  // WHEN 2000 bad datagrams come from the server's address over 2 s, between its frames
  const Bytes recorded = recorded_frame();
  ASSERT_EQ(recorded.size(), 336u);
  std::mt19937_64 rng(kSeed);
  UdpSocket flood(Endpoint{"127.0.0.1", 0});
  std::array<int, kKinds> sent_by_kind{};
  const std::size_t frames_before = server.frames().size();
  for (int i = 0; i < kFloodDatagrams; ++i) {
    const auto kind = static_cast<Kind>(rng() % kKinds);
    const Bytes bytes = bad_datagram(rng, kind, server.last_frame_bytes(), recorded);
    ASSERT_TRUE(flood.send_to(bytes, target) || bytes.empty());
    ++sent_by_kind[kind];
    // Pacing: ten every 10 ms, so that the flood interleaves with the stream.
    if (i % 10 == 9) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::size_t frames_during = server.frames().size() - frames_before;
  ASSERT_TRUE(recorder.wait_for(
      [&](const auto& s) {
        return count(s, kAlpha, StateQuality::kValid) >= frames_before + frames_during + 20;
      },
      5.0));
  EXPECT_EQ(gateway.stop(), 0) << "the gateway survived the flood and exits cleanly";
  server.stop();

  // THEN every published sample is right: no corrupted value ever came out as a pose
  const auto b = bodies();
  std::map<std::string, int> wrong_by_reason;
  std::map<int, int> published_by_quality;
  std::size_t posed = 0;
  for (const auto& r : recorder.samples()) {
    if (r.state.agent_id != kAlpha && r.state.agent_id != kBravo) continue;
    ++published_by_quality[static_cast<int>(r.state.quality)];
    if (r.state.quality != StateQuality::kValid && r.state.quality != StateQuality::kFirstFrame) {
      continue;
    }
    ++posed;
    const std::string why =
        wrong(r, r.state.agent_id == kAlpha ? b[0].trajectory : b[1].trajectory, server);
    if (!why.empty()) {
      ++wrong_by_reason[why];
      ADD_FAILURE() << "agent " << r.state.agent_id << " frame " << r.state.frame_number
                    << " quality " << static_cast<int>(r.state.quality) << ": wrong " << why
                    << " (position " << r.state.p_W.transpose() << ")";
    }
  }
  // The stream went on through the flood: nearly every frame sent then was published.
  const std::size_t alpha_valid = count(recorder.samples(), kAlpha, StateQuality::kValid);
  EXPECT_GE(alpha_valid + 10, server.frames().size() * 9 / 10);

  std::ostringstream report;
  report << "flood: " << kFloodDatagrams << " datagrams (";
  for (int k = 0; k < kKinds; ++k)
    report << (k ? ", " : "") << kKindNames[k] << " " << sent_by_kind[k];
  report << ") during " << frames_during << " stream frames\npublished with a pose " << posed
         << "; by quality:";
  for (const auto& [q, n] : published_by_quality) report << " " << q << ":" << n;
  std::size_t wrong_total = 0;
  for (const auto& [why, n] : wrong_by_reason) wrong_total += static_cast<std::size_t>(n);
  report << "; wrong " << wrong_total << "\n";
  const std::string text = read_text(log);
  const auto last = text.rfind("stopping;");
  report << "gateway: " << (last == std::string::npos ? text : text.substr(last));
  // Best-effort DDS may lose a sample on a loaded machine: the check covers what arrived, and
  // says how much of what the gateway published that was.
  std::size_t received = 0;
  for (const auto& [q, n] : published_by_quality) received += static_cast<std::size_t>(n);
  const auto published_at = text.rfind("published ");
  if (published_at != std::string::npos) {
    report << "checked " << received << " samples of the "
           << std::stoul(text.substr(published_at + 10)) << " the gateway published\n";
  }
  std::printf("%s\n", report.str().c_str());
  RecordProperty("flood", report.str());
  EXPECT_EQ(wrong_total, 0u);
  EXPECT_NE(last, std::string::npos) << text;
  std::remove(log.c_str());
}

}  // namespace
}  // namespace wingswarm::mocap::testing
