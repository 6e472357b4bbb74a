// Two real DDS participants in two processes exchange state and trajectory samples through the
// project's QoS profiles.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::dds {
namespace {

int test_domain() { return 100 + static_cast<int>(getpid() % 100); }

// Child: publishes agent 5's state at 100 Hz for at most `seconds`, then exits.
[[noreturn]] void run_publisher(int domain, Transport transport, double seconds) {
  int code = 0;
  try {
    Participant participant({domain, "pubsub_test_writer", "", transport, "", {}, {}, {}});
    Writer<msg::StatePubSubType> writer(participant, topics::kState, profiles::kState);
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (std::uint64_t frame = 0; std::chrono::steady_clock::now() < end; ++frame) {
      core::MeasuredState s;
      s.agent_id = 5;
      s.frame_number = frame;
      s.stamp = 0.01 * static_cast<double>(frame);
      s.p_W = {1.0, 2.0, static_cast<double>(frame)};
      writer.write(to_msg(s));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // the stream's 100 Hz rate
    }
  } catch (...) {
    code = 3;
  }
  _exit(code);
}

void receive_states(Transport transport) {
  const int domain = test_domain();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) run_publisher(domain, transport, 15.0);

  std::mutex mutex;
  std::condition_variable cv;
  int good = 0;
  std::uint64_t last_frame = 0;
  {
    Participant participant({domain, "pubsub_test_reader", "", transport, "", {}, {}, {}});
    Reader<msg::StatePubSubType> reader(
        participant, topics::kState, profiles::kState,
        [&](const msg::State& m, const eprosima::fastdds::dds::SampleInfo&) {
          const auto s = from_msg(m);
          std::lock_guard<std::mutex> lock(mutex);
          if (s && s->agent_id == 5 && s->p_W.z() == static_cast<double>(s->frame_number) &&
              std::abs(s->stamp - 0.01 * static_cast<double>(s->frame_number)) < 1e-9) {
            ++good;
            last_frame = s->frame_number;
          }
          cv.notify_all();
        });
    std::unique_lock<std::mutex> lock(mutex);
    const bool got = cv.wait_for(lock, std::chrono::seconds(12), [&] { return good >= 50; });
    EXPECT_TRUE(got) << "received " << good << " good samples";
    EXPECT_GT(last_frame, 0u);
  }
  kill(child, SIGTERM);
  int status = 0;
  waitpid(child, &status, 0);
}

TEST(PubSub, StateSamplesCrossProcessesWithBuiltinTransports) { receive_states(Transport::kDefault); }

TEST(PubSub, StateSamplesCrossProcessesOverUdpOnly) { receive_states(Transport::kUdpOnly); }

TEST(PubSub, BadDomainIdIsAClearError) {
  try {
    Participant p({400, "bad", "", Transport::kDefault, "", {}, {}, {}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("400"), std::string::npos);
  }
}

TEST(PubSub, MissingQosFileIsAClearError) {
  try {
    Participant p({1, "bad", "/nonexistent/profiles.xml", Transport::kDefault, "", {}, {}, {}});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/profiles.xml"), std::string::npos);
  }
}

TEST(PubSub, MatchedParticipantsLeaveTheOwnEndpointsOut) {
  // GIVEN a participant with a trajectory writer and reader (which match each other), and two
  // others each with one of them
  const int domain = 200 + static_cast<int>(getpid() % 30);  // apart from the other tests'
  Participant a({domain, "pubsub_test_a", "", Transport::kUdpOnly, "", {}, {}, {}});
  Writer<msg::TrajectoryPubSubType> a_writer(a, topics::kTrajectory, profiles::kTrajectory);
  Reader<msg::TrajectoryPubSubType> a_reader(a, topics::kTrajectory, profiles::kTrajectory, {});
  Participant b({domain, "pubsub_test_b", "", Transport::kUdpOnly, "", {}, {}, {}});
  Reader<msg::TrajectoryPubSubType> b_reader(b, topics::kTrajectory, profiles::kTrajectory, {});
  Participant c({domain, "pubsub_test_c", "", Transport::kUdpOnly, "", {}, {}, {}});
  Writer<msg::TrajectoryPubSubType> c_writer(c, topics::kTrajectory, profiles::kTrajectory);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((a_writer.matched_readers() < 2 || a_reader.matched_writers() < 2) &&
         std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // THEN each endpoint counts two matches, but only one other participant
  ASSERT_EQ(a_writer.matched_readers(), 2);  // its own reader and b's
  ASSERT_EQ(a_reader.matched_writers(), 2);  // its own writer and c's
  const auto readers = a_writer.matched_participants();
  const auto writers = a_reader.matched_participants();
  ASSERT_EQ(readers.size(), 1u);
  ASSERT_EQ(writers.size(), 1u);
  EXPECT_NE(*readers.begin(), *writers.begin());  // b and c
  EXPECT_EQ(*readers.begin(), b.get()->guid().guidPrefix);
  EXPECT_EQ(*writers.begin(), c.get()->guid().guidPrefix);
}

}  // namespace
}  // namespace wingswarm::dds
