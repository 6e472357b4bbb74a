#pragma once
// Test support for the gateway integration tests: a known trajectory, test NatNet and VRPN
// servers speaking the real packet layouts on 127.0.0.1, the gateway as a child process, and a
// DDS reader recording what it publishes. Everything is bounded by timeouts.

#include <sys/types.h>

#include <wingswarm/msg/StatePubSubTypes.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "natnet_protocol.hpp"
#include "socket.hpp"
#include "wingswarm/core/swarm_types.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::mocap::testing {

using SteadyTime = std::chrono::steady_clock::time_point;

/// Swarm clock (system clock) [s].
double system_now();
/// A DDS domain for this test process (keeps parallel test runs apart).
int test_domain();

/// The world-frame motion of one body: a climbing, banking circle. Times tau [s] from the
/// server's start; frames W (z up) and B (x forward, y left, z up).
struct Trajectory {
  Eigen::Vector3d center{1.0, -2.0, 3.0};  ///< [m]
  double radius = 3.0;                     ///< [m]
  double omega = 2.0;                      ///< turn rate [rad/s]
  double phase = 0.0;                      ///< [rad]
  Eigen::Vector3d p_W(double tau) const;
  Eigen::Vector3d v_W(double tau) const;
  /// roll, pitch, continuous yaw [rad].
  Eigen::Vector3d euler(double tau) const;
  Eigen::Vector3d w_B(double tau) const;
};

/// Motive's Y-up axes M from W (z up): x_M = x_W, y_M = z_W, z_M = -y_W.
Eigen::Vector3d to_motive(const Eigen::Vector3d& v_W);
/// The position NatNet puts on the wire for trajectory time tau (floats in Motive's axes),
/// converted back to W exactly as the gateway must.
Eigen::Vector3d natnet_wire_position(const Trajectory& t, double tau);
/// The stream quaternion (x, y, z, w) of a rigid body defined level, nose along Motive's x.
Eigen::Quaterniond motive_attitude(const Eigen::Vector3d& euler_zyx);

/// A body a test server streams.
struct TestBody {
  std::int32_t id = 0;
  std::string name;
  Trajectory trajectory;
};

/// One frame as a test server sent it.
struct SentFrame {
  std::uint64_t frame_number = 0;
  double tau = 0.0;          ///< trajectory time [s]
  double frame_time = 0.0;   ///< the frame's true time on the swarm clock [s]
  SteadyTime sent;           ///< when it left the server
  std::map<std::int32_t, bool> tracked;  ///< per body id
};

/// Shared bookkeeping of both test servers.
class TestServerBase {
 public:
  explicit TestServerBase(std::vector<TestBody> bodies, double rate, double latency);
  virtual ~TestServerBase() = default;

  /// Stop sending (NatNet: params bit cleared; VRPN: reports omitted) for a body.
  void set_tracked(std::int32_t id, bool tracked);
  /// Frames sent so far.
  std::vector<SentFrame> frames() const;
  std::optional<SentFrame> frame(std::uint64_t frame_number) const;
  /// Swarm time of frame tau = 0 [s].
  double start_time() const { return start_system_; }
  const std::vector<TestBody>& bodies() const { return bodies_; }
  /// When each report of a body had been handed to the kernel in full (it is then readable by
  /// the gateway at once on loopback).
  std::vector<SteadyTime> body_sends(std::int32_t id) const;

 protected:
  // Next frame's tau and the steady time it is due to be sent.
  SteadyTime due(std::uint64_t k) const;
  void record(const SentFrame& f);
  std::map<std::int32_t, bool> tracked_now() const;
  void record_body_sent(std::int32_t id, SteadyTime at);

  std::vector<TestBody> bodies_;
  double rate_;
  double latency_;
  double start_system_;
  SteadyTime start_steady_;
  mutable std::mutex mutex_;
  std::map<std::int32_t, bool> tracked_;
  std::vector<SentFrame> frames_;
  std::map<std::int32_t, std::vector<SteadyTime>> body_sends_;
};

/// Settings of a test NatNet server.
struct NatNetServerOptions {
  natnet::Version version{4, 1, 0, 0};
  std::uint16_t command_port = 0;     ///< 0: any free port
  bool multicast = false;
  std::string multicast_group = "239.255.42.99";
  std::uint16_t data_port = 0;        ///< multicast data port announced in SERVERINFO
  double rate = 100.0;                ///< [Hz]
  double latency = 0.004;             ///< mid-exposure to transmit [s]
  std::uint64_t clock_frequency = 10000000;  ///< [ticks/s]
  bool send_junk = true;              ///< also send broken packets between frames
  bool stream = true;                 ///< false: answers CONNECT but sends no frames
  bool answer_echo = true;            ///< answers ECHOREQUEST with its clock
  /// Server clock rate minus 1: its clock (frames' ticks and echo answers) runs this much fast.
  double clock_drift = 0.0;
  /// Answers only a CONNECT with the SDK's 264-byte payload, as a server that checks it.
  bool require_hello = true;
  bool bind_any = false;              ///< command socket on 0.0.0.0 (receives broadcasts)
};

/// A NatNet server on 127.0.0.1 streaming TestBody trajectories in Motive's Y-up axes.
class NatNetTestServer : public TestServerBase {
 public:
  NatNetTestServer(const NatNetServerOptions& options, std::vector<TestBody> bodies);
  ~NatNetTestServer() override;
  std::uint16_t command_port() const { return command_port_; }
  /// Clients registered by CONNECT or KEEPALIVE.
  std::size_t clients() const;
  std::uint64_t keepalives() const { return keepalives_.load(); }
  /// Endpoints of the clients registered.
  std::vector<Endpoint> client_endpoints() const;
  /// The last CONNECT payload received, and how many DISCOVERY broadcasts were answered.
  std::optional<natnet::ClientHello> last_hello() const;
  std::uint64_t discoveries() const { return discoveries_.load(); }
  std::uint64_t echoes() const { return echoes_.load(); }
  /// The bytes of the last frame sent (empty before the first).
  std::vector<std::uint8_t> last_frame_bytes() const;
  void stop();

 private:
  void run();
  void handle_commands();
  void send_frame(std::uint64_t k);

  NatNetServerOptions options_;
  std::unique_ptr<UdpSocket> command_;
  std::unique_ptr<UdpSocket> data_;  // multicast sender
  std::uint16_t command_port_ = 0;
  std::uint64_t server_ticks(double seconds_since_start) const;
  std::vector<Endpoint> clients_;
  std::optional<natnet::ClientHello> last_hello_;
  std::vector<std::uint8_t> last_frame_;
  std::atomic<std::uint64_t> keepalives_{0};
  std::atomic<std::uint64_t> discoveries_{0};
  std::atomic<std::uint64_t> echoes_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// Settings of a test VRPN server.
struct VrpnServerOptions {
  std::uint16_t port = 0;   ///< 0: any free port
  double rate = 100.0;      ///< [Hz]
  double latency = 0.002;   ///< frame time to send [s]
};

/// A VRPN server on 127.0.0.1 (TCP): cookie, descriptions, then Pos_Quat reports, written in
/// varying patterns: several messages per write, messages split across writes, descriptions
/// and other message types between reports.
class VrpnTestServer : public TestServerBase {
 public:
  VrpnTestServer(const VrpnServerOptions& options, std::vector<TestBody> bodies);
  ~VrpnTestServer() override;
  std::uint16_t port() const { return port_; }
  std::uint64_t connections() const { return connections_.load(); }
  void stop();

 private:
  void run();
  bool serve(int fd);

  VrpnServerOptions options_;
  FileDescriptor listener_;
  std::uint16_t port_ = 0;
  std::atomic<std::uint64_t> connections_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// The real wingswarm-mocap executable, started with a config file; SIGTERM on destruction.
class GatewayProcess {
 public:
  /// @param log_file where its stdout and stderr go ("": inherited).
  explicit GatewayProcess(const std::string& config_yaml, const std::string& log_file = "",
                          double stats_interval = 0.0);
  ~GatewayProcess();
  /// Sends SIGTERM and waits (at most `timeout` [s]); the exit status, or -1 if it was killed.
  int stop(double timeout = 5.0);
  /// Waits for it to end by itself (at most `timeout` [s]); the exit status, or -2 if it runs on.
  int wait_exit(double timeout);

 private:
  std::string config_path_;
  pid_t pid_ = -1;
};

/// One state sample as the test's DDS reader received it.
struct Received {
  core::MeasuredState state;
  SteadyTime at;
};

/// A DDS participant of its own, reading the state topic.
class StateRecorder {
 public:
  explicit StateRecorder(int domain);
  /// Waits until `done(samples)` holds or `timeout` [s] passes; returns whether it held.
  bool wait_for(const std::function<bool(const std::vector<Received>&)>& done, double timeout);
  std::vector<Received> samples() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Received> samples_;
  dds::Participant participant_;
  dds::Reader<msg::StatePubSubType> reader_;
};

/// Samples of one agent with one quality.
std::size_t count(const std::vector<Received>& s, core::AgentId agent,
                  std::optional<core::StateQuality> quality = std::nullopt);

/// The whole of a text file ("" if it cannot be read).
std::string read_text(const std::string& path);
/// Lines of `text` containing `needle`.
std::size_t count_lines(const std::string& text, const std::string& needle);

/// Wraps an angle to (-pi, pi].
double wrap(double a);

}  // namespace wingswarm::mocap::testing

namespace wingswarm::mocap::testing {
/// Fails for every invalid sample (other than a first frame) that no pause of the server
/// explains: a gap of more than one frame period between two sends of that agent's body (a
/// loaded machine can deschedule the server's thread for longer than the silence timeout).
void expect_invalid_only_after_server_pauses(const std::vector<Received>& samples,
                                             const TestServerBase& server,
                                             const std::map<core::AgentId, std::int32_t>& bodies);
}  // namespace wingswarm::mocap::testing
