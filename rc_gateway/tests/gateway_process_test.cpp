// The rc_gateway executable as a lab runs it, on a pseudo-terminal whose far end this test plays:
// --domain puts it on that DDS domain (its config says 0); health lists the calibration's
// channels only; before the first acknowledgement its summary line reads "rtt none" and health
// carries no round trip (-1), which `wingswarm topic echo` shows as none; once the far end
// acknowledges each frame, both show one.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "rc_shared/msp.hpp"
#include "rc_shared/rc_frame.hpp"
#include "wingswarm/dds/participant.hpp"

extern char** environ;

namespace wingswarm::rc {
namespace {

int test_domain() { return 150 + static_cast<int>((getpid() + 40) % 80); }

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream o;
  o << f.rdbuf();
  return o.str();
}

// Starts argv[0] with stdout and stderr into `log`; the pid, or -1.
pid_t spawn(std::vector<std::string> args, const std::string& log) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

// Reads the gateway's frames from the pty's master; acknowledges each once `ack` is set.
class FarEnd {
 public:
  explicit FarEnd(int master) : master_(master) {
    thread_ = std::jthread([this](std::stop_token stop) {
      MspDecoder decoder;
      while (!stop.stop_requested()) {
        pollfd p{master_, POLLIN, 0};
        if (::poll(&p, 1, 10) != 1) continue;
        std::uint8_t bytes[256];
        const auto n = ::read(master_, bytes, sizeof bytes);
        for (ssize_t i = 0; i < n; ++i) decoder.push(bytes[i]);
        MspFrame frame;
        while (decoder.poll(&frame)) {
          ++frames;
          if (!ack.load()) continue;
          std::uint8_t reply[16];
          const std::size_t size = encode_set_raw_rc_ack(reply, sizeof reply);
          if (::write(master_, reply, size) != static_cast<ssize_t>(size)) ++write_failures;
        }
      }
    });
  }
  std::atomic<bool> ack{false};
  std::atomic<int> frames{0};
  std::atomic<int> write_failures{0};

 private:
  int master_;
  std::jthread thread_;
};

TEST(RcGatewayProcess, DomainOptionChannelsAndNoRoundTripBeforeTheFirstAcknowledgement) {
  int master = -1, slave = -1;
  ASSERT_EQ(openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
  const std::string port = ttyname(slave);
  const std::string base = "/tmp/wingswarm_rc_process_" + std::to_string(getpid());
  std::ofstream(base + ".yaml") << "agent_id: 3\ndds: {domain: 0}\n"
                                << "serial: {port: /dev/null, baud: 250000}\n"
                                << "calibration: " << WINGSWARM_RC_CONFIG_DIR
                                << "/calibration_example.yaml\n";
  // GIVEN a reader of link health on a domain of this test's own
  const int domain = test_domain();
  dds::ParticipantSettings settings;
  settings.domain_id = domain;
  settings.name = "rc_process_test";
  dds::Participant participant(settings);
  std::mutex mutex;
  std::vector<msg::RcLinkHealth> health;
  dds::Reader<msg::RcLinkHealthPubSubType> reader(
      participant, dds::topics::kRcLinkHealth, dds::profiles::kRcLinkHealth,
      [&](const msg::RcLinkHealth& h, const eprosima::fastdds::dds::SampleInfo&) {
        std::lock_guard<std::mutex> lock(mutex);
        health.push_back(h);
      });
  FarEnd far_end(master);
  // WHEN rc_gateway runs with --domain and a far end that does not answer yet
  const pid_t pid = spawn({WINGSWARM_RC_GATEWAY, "-c", base + ".yaml", "--port", port,
                           "--domain", std::to_string(domain), "--stats-interval", "0.3"},
                          base + ".log");
  ASSERT_GT(pid, 0);
  const auto wait_until = [&](const std::function<bool()>& done, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!done() && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling bounded waits
    }
    return done();
  };
  const auto samples = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return health;
  };
  ASSERT_TRUE(
      wait_until([&] { return samples().size() >= 5 && far_end.frames.load() >= 20; }, 15.0))
      << read_text(base + ".log");
  // THEN health arrives on that domain, with the five configured channels and no round trip
  const std::size_t before_acks = samples().size();
  for (const auto& h : samples()) {
    EXPECT_EQ(h.agent_id(), 3u);
    EXPECT_EQ(h.channels().size(), 5u) << "the calibration's channels only";
    EXPECT_EQ(h.round_trip_time(), -1.0) << "nothing acknowledged yet";
  }
  ASSERT_TRUE(wait_until(
      [&] { return read_text(base + ".log").find("rtt none") != std::string::npos; }, 5.0))
      << read_text(base + ".log");
  // ... and `wingswarm topic echo` shows the same to a person
  {
    const pid_t echo_pid = spawn({WINGSWARM_TOOL, "topic", "echo", "rc_link_health", "--domain",
                                  std::to_string(domain), "--count", "3", "--duration", "10"},
                                 base + ".echo");
    ASSERT_GT(echo_pid, 0);
    int echo_status = 0;
    ASSERT_EQ(waitpid(echo_pid, &echo_status, 0), echo_pid);
    const std::string lines = read_text(base + ".echo");
    std::remove((base + ".echo").c_str());
    EXPECT_TRUE(WIFEXITED(echo_status) && WEXITSTATUS(echo_status) == 0) << lines;
    EXPECT_NE(lines.find("round_trip_time=none"), std::string::npos) << lines;
    EXPECT_NE(lines.find("link_state="), std::string::npos) << lines;
    // Five pulses between the brackets.
    const auto open = lines.find("channels=[");
    ASSERT_NE(open, std::string::npos) << lines;
    const std::string pulses = lines.substr(open + 10, lines.find(']', open) - open - 10);
    EXPECT_EQ(std::count(pulses.begin(), pulses.end(), ' '), 4) << pulses;
  }
  // WHEN the far end acknowledges every frame THEN a round trip is shown
  far_end.ack.store(true);
  ASSERT_TRUE(wait_until(
      [&] {
        const auto s = samples();
        return s.size() > before_acks && s.back().round_trip_time() > 0.0 &&
               read_text(base + ".log").find(" ms; commands") != std::string::npos;
      },
      10.0))
      << read_text(base + ".log");
  EXPECT_LT(samples().back().round_trip_time(), 0.1);
  kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_text(base + ".log");
  EXPECT_EQ(far_end.write_failures.load(), 0);
  ::close(slave);
  std::remove((base + ".yaml").c_str());
  std::remove((base + ".log").c_str());
}

}  // namespace
}  // namespace wingswarm::rc
