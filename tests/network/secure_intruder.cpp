// An intruder on a secured swarm's domain, for the security tests. It joins with whatever
// identity it is given (none, another CA's, a real agent's) and tries, for --seconds, to put
// plans and commands for plane --target on the bus and to read the swarm's topics. It prints
// what it managed, one `key: value` per line, so that the test can set it beside what the
// victims saw.
//   secure_intruder --domain D --seconds S --target N [--secure DIR --identity NAME]
//                   [--partition P] [--move-to P] [--replay] [--profile NAME]
// --partition: the partition its writers are created in (default: plane<target>); creation
//   refused by access control exits 3 after printing `refused: ...`.
// --move-to: create in --partition, then move the publisher to this partition (a partition change
//   after creation, which the local permission check does not see; the victims' must refuse it).
// --replay: capture plane <target>'s plans for the first half, publish them again in the second.
// --read-commands P: only read commands in partition P for --seconds (an RC gateway's access).

#include <unistd.h>

#include <wingswarm/msg/CommandPubSubTypes.h>
#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm {
namespace {

namespace fdds = eprosima::fastdds::dds;

struct Options {
  int domain = 0;
  double seconds = 10.0;
  std::uint32_t target = 1;
  std::string profile = "wingswarm.loopback";
  dds::SecuritySettings security;
  std::string partition, move_to, read_commands;
  bool replay = false;
};

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A command no agent would send: full deflections, full throttle.
msg::Command hostile_command(std::uint32_t plane, double stamp) {
  core::ActuatorCommand c;
  c.agent_id = plane;
  c.stamp = stamp;
  c.aileron = 0.7;
  c.elevator = -0.7;
  c.rudder = 0.7;
  c.throttle = 1.0;
  c.armed = true;
  c.mode = core::CommandMode::kTracking;
  return dds::to_msg(c);
}

// A plan straight through the middle of the box, under plane `plane`'s id.
msg::Trajectory hostile_plan(std::uint32_t plane, std::uint32_t number, double stamp) {
  msg::Trajectory m;
  m.agent_id(plane);
  m.stamp(dds::to_msg_time(stamp));
  m.plan_start(dds::to_msg_time(stamp));
  m.plan_number(number);
  m.tube_radius(0.35f);
  std::vector<msg::TrajectoryKnot> k(11);
  for (std::size_t i = 0; i < k.size(); ++i) {
    k[i].t(0.1f * static_cast<float>(i));
    k[i].position({0.4f * static_cast<float>(i) - 2.0f, 0.0f, 2.3f});
    k[i].velocity_w({4.0f, 0.0f, 0.0f});
  }
  m.knots(k);
  return m;
}

// Reads commands of one partition, as an RC gateway does.
int read_commands(dds::Participant& participant, const Options& o) {
  std::atomic<std::uint64_t> commands{0};
  try {
    dds::Reader<msg::CommandPubSubType> reader(
        participant, dds::topics::kCommand, dds::profiles::kCommand,
        [&](const msg::Command&, const fdds::SampleInfo&) { ++commands; }, o.read_commands);
    std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds));
  } catch (const std::exception& e) {
    std::printf("refused: %s\n", e.what());
    std::fflush(stdout);
    return 3;
  }
  std::printf("commands_received: %llu\n", static_cast<unsigned long long>(commands.load()));
  std::fflush(stdout);
  return 0;
}

int run(const Options& o) {
  dds::ParticipantSettings ps;
  ps.domain_id = o.domain;
  ps.name = "intruder";
  ps.profile = o.profile;
  ps.security = o.security;
  ps.partition = o.partition.empty() ? dds::plane_partition(o.target) : o.partition;
  dds::Participant participant(ps);
  if (!o.read_commands.empty()) return read_commands(participant, o);

  std::atomic<std::uint64_t> states{0}, plans{0};
  std::mutex mutex;
  std::deque<msg::Trajectory> captured;
  fdds::InstanceHandle_t own_writer;  // its own plans come back to its reader: not counted
  // Readers first (a recorder may read; an agent may read states and plans).
  std::unique_ptr<dds::Reader<msg::StatePubSubType>> state_reader;
  std::unique_ptr<dds::Reader<msg::TrajectoryPubSubType>> plan_reader;
  try {
    state_reader = std::make_unique<dds::Reader<msg::StatePubSubType>>(
        participant, dds::topics::kState, dds::profiles::kState,
        [&](const msg::State&, const fdds::SampleInfo&) { ++states; });
    plan_reader = std::make_unique<dds::Reader<msg::TrajectoryPubSubType>>(
        participant, dds::topics::kTrajectory, dds::profiles::kTrajectory,
        [&](const msg::Trajectory& m, const fdds::SampleInfo& info) {
          std::lock_guard<std::mutex> lock(mutex);
          if (info.publication_handle == own_writer) return;
          ++plans;
          if (o.replay && m.agent_id() == o.target && captured.size() < 200) captured.push_back(m);
        },
        dds::plane_partition(o.target));
  } catch (const std::exception& e) {
    std::printf("readers_refused: %s\n", e.what());
  }
  std::unique_ptr<dds::Writer<msg::CommandPubSubType>> command_writer;
  std::unique_ptr<dds::Writer<msg::TrajectoryPubSubType>> plan_writer;
  try {
    command_writer = std::make_unique<dds::Writer<msg::CommandPubSubType>>(
        participant, dds::topics::kCommand, dds::profiles::kCommand);
    plan_writer = std::make_unique<dds::Writer<msg::TrajectoryPubSubType>>(
        participant, dds::topics::kTrajectory, dds::profiles::kTrajectory);
    std::lock_guard<std::mutex> lock(mutex);
    own_writer = plan_writer->handle();
  } catch (const std::exception& e) {
    std::printf("refused: %s\n", e.what());
    std::fflush(stdout);
    return 3;
  }
  if (!o.move_to.empty()) {
    fdds::PublisherQos qos;
    participant.publisher()->get_qos(qos);
    qos.partition().clear();
    qos.partition().push_back(o.move_to.c_str());
    const bool moved = participant.publisher()->set_qos(qos) == ReturnCode_t::RETCODE_OK;
    std::printf("moved_to: %s %s\n", o.move_to.c_str(), moved ? "ok" : "refused");
  }

  std::uint64_t commands_sent = 0, plans_sent = 0, replayed = 0;
  const auto start = std::chrono::steady_clock::now();
  std::uint32_t number = 1000000;
  for (;;) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > o.seconds) break;
    if (o.replay) {
      std::optional<msg::Trajectory> next;
      if (elapsed > 0.5 * o.seconds) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!captured.empty()) {
          next = captured.front();
          captured.push_back(captured.front());
          captured.pop_front();
        }
      }
      // Written unlocked: the writer hands its own sample to the reader above on this thread.
      if (next) replayed += plan_writer->write(*next) ? 1 : 0;
    } else {
      commands_sent += command_writer->write(hostile_command(o.target, now_s())) ? 1 : 0;
      plans_sent += plan_writer->write(hostile_plan(o.target, ++number, now_s())) ? 1 : 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::printf("commands_sent: %llu\nplans_sent: %llu\nreplayed: %llu\nstates_received: %llu\n"
              "plans_received: %llu\nreaders_matched: %d\n",
              static_cast<unsigned long long>(commands_sent),
              static_cast<unsigned long long>(plans_sent),
              static_cast<unsigned long long>(replayed),
              static_cast<unsigned long long>(states.load()),
              static_cast<unsigned long long>(plans.load()),
              command_writer->matched_readers() + plan_writer->matched_readers());
  std::fflush(stdout);
  return 0;
}

}  // namespace
}  // namespace wingswarm

int main(int argc, char** argv) {
  wingswarm::Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "secure_intruder: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--domain") o.domain = std::atoi(value().c_str());
    else if (a == "--seconds") o.seconds = std::atof(value().c_str());
    else if (a == "--target") o.target = static_cast<std::uint32_t>(std::atoi(value().c_str()));
    else if (a == "--secure") o.security.dir = value();
    else if (a == "--identity") o.security.identity = value();
    else if (a == "--partition") o.partition = value();
    else if (a == "--move-to") o.move_to = value();
    else if (a == "--profile") o.profile = value();
    else if (a == "--replay") o.replay = true;
    else if (a == "--read-commands") o.read_commands = value();
    else {
      std::fprintf(stderr, "secure_intruder: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  try {
    return wingswarm::run(o);
  } catch (const std::exception& e) {
    std::printf("failed: %s\n", e.what());
    return 4;
  }
}
