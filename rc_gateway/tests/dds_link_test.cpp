// The gateway's DDS side across two processes: only its own plane's commands come through
// (others are counted), and its link-health samples reach another participant.

#include "wingswarm/rc/dds_link.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <wingswarm/msg/CommandPubSubTypes.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

#if defined(__SANITIZE_ADDRESS__)
// Fast DDS 2.9 (Debian's libfastrtps) frees its RTPSReader with a mismatched delete size when a
// data reader is deleted; the project's own idl_pubsub_test trips on it the same way. Only that
// check is switched off, only in this DDS test binary: everything else ASan checks still runs.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
#endif

namespace wingswarm::rc {
namespace {

constexpr std::uint64_t kMarker = 4242;  // frames_sent value the child looks for

int test_domain() { return 150 + static_cast<int>(getpid() % 80); }

// Child: an agent publishing commands for planes 7 and 8 at 50 Hz and listening for plane 7's
// link health. Exits 0 once it saw a marked health sample, 4 after `seconds` without one.
[[noreturn]] void run_agents(int domain, double seconds) {
  int code = 4;
  try {
    // Plane 7's agent (its partition), and plane 8's claiming to command plane 7.
    dds::Participant participant({domain, "rc_dds_link_test_agents", "", dds::Transport::kDefault,
                                  "", {}, dds::plane_partition(7), {}});
    dds::Writer<msg::CommandPubSubType> writer(participant, dds::topics::kCommand,
                                               dds::profiles::kCommand);
    dds::Participant other({domain, "rc_dds_link_test_other", "", dds::Transport::kDefault, "", {},
                            dds::plane_partition(8), {}});
    dds::Writer<msg::CommandPubSubType> other_writer(other, dds::topics::kCommand,
                                                     dds::profiles::kCommand);
    std::atomic<bool> seen{false};
    dds::Reader<msg::RcLinkHealthPubSubType> reader(
        participant, dds::topics::kRcLinkHealth, dds::profiles::kRcLinkHealth,
        [&](const msg::RcLinkHealth& h, const eprosima::fastdds::dds::SampleInfo&) {
          if (h.agent_id() == 7 && h.frames_sent() == kMarker &&
              h.link_state() == msg::RcLinkState::kHold && h.channels().size() > 1 &&
              h.channels()[1] == 1750) {
            seen.store(true);
          }
        });
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    auto next = std::chrono::steady_clock::now();
    for (int i = 0; std::chrono::steady_clock::now() < end && !seen.load(); ++i) {
      for (core::AgentId id : {7U, 8U}) {
        core::ActuatorCommand c;
        c.agent_id = id;
        c.stamp = 0.02 * i;
        c.aileron = id == 7 ? 0.1 : -0.3;
        c.throttle = 0.4;
        c.armed = true;
        c.mode = core::CommandMode::kTracking;
        writer.write(dds::to_msg(c));
        if (id == 7) {
          c.aileron = 0.9;  // never forwarded: plane 8's partition is not plane 7's
          other_writer.write(dds::to_msg(c));
        }
      }
      next += std::chrono::milliseconds(20);  // the agents' 50 Hz command rate
      std::this_thread::sleep_until(next);
    }
    if (seen.load()) code = 0;
  } catch (...) {
    code = 3;
  }
  _exit(code);
}

TEST(RcDdsLink, ForwardsOnlyItsPlanesCommandsAndPublishesLinkHealth) {
  const int domain = test_domain();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) run_agents(domain, 20.0);

  std::mutex mutex;
  std::condition_variable cv;
  std::vector<core::ActuatorCommand> got;
  int status = -1;
  {
    dds::Participant participant(
        {domain, "rc_dds_link_test_gateway", "", dds::Transport::kDefault, "", {}, {}, {}});
    DdsLink link(participant, 7, [&](const core::ActuatorCommand& c) {
      std::lock_guard<std::mutex> lock(mutex);
      got.push_back(c);
      cv.notify_all();
    });
    {
      std::unique_lock<std::mutex> lock(mutex);
      EXPECT_TRUE(cv.wait_for(lock, std::chrono::seconds(12), [&] { return got.size() >= 25; }))
          << got.size() << " commands";
    }
    EXPECT_GT(link.commands_other_agents(), 0U);
    EXPECT_EQ(link.commands_malformed(), 0U);

    LinkHealth h;
    h.agent_id = 7;
    h.frames_sent = kMarker;
    h.state = LinkState::kHold;
    h.channels = {1500, 1750, 1500, 1500, 2000, 0, 0, 0};
    h.channel_count = 5;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(12);
    while (std::chrono::steady_clock::now() < deadline) {
      link.publish(h);
      if (waitpid(child, &status, WNOHANG) == child) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // health publication rate
    }
  }
  if (status == -1) {
    kill(child, SIGTERM);
    waitpid(child, &status, 0);
    FAIL() << "the agents never saw the link health";
  }
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::lock_guard<std::mutex> lock(mutex);
  for (const auto& c : got) {
    ASSERT_EQ(c.agent_id, 7U);
    ASSERT_DOUBLE_EQ(c.aileron, 0.1);
  }
}

TEST(RcDdsLink, HealthMessageCarriesEveryField) {
  LinkHealth h;
  h.agent_id = 2;
  h.frames_sent = 10;
  h.frames_acknowledged = 9;
  h.round_trip_time_s = 0.004;
  h.last_ack_age_s = 0.012;
  h.state = LinkState::kFailsafe;
  h.channels = {1000, 1500, 1520, 1500, 1000, 0, 0, 0};
  h.channel_count = 5;
  const auto m = to_msg(h, 12.5);
  EXPECT_EQ(m.agent_id(), 2U);
  EXPECT_EQ(m.stamp().sec(), 12);
  EXPECT_EQ(m.stamp().nanosec(), 500000000U);
  EXPECT_EQ(m.frames_sent(), 10U);
  EXPECT_EQ(m.frames_acknowledged(), 9U);
  EXPECT_DOUBLE_EQ(m.round_trip_time(), 0.004);
  EXPECT_DOUBLE_EQ(m.last_ack_age(), 0.012);
  EXPECT_EQ(m.link_state(), msg::RcLinkState::kFailsafe);
  ASSERT_EQ(m.channels().size(), 5U) << "the configured channels only";
  EXPECT_EQ(m.channels()[2], 1520);
}

}  // namespace
}  // namespace wingswarm::rc
