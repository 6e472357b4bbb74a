// The swarm as separate processes: wingswarm-world and one wingswarm-agent per plane, each its
// own DDS participant, started by `wingswarm fly`'s launcher on a DDS domain of the test's own.
// Real processes, real DDS over loopback UDP, real time (but for the lockstep comparison).

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "child_process.hpp"
#include "flight_test_support.hpp"
#include "csv_table.hpp"
#include "swarm_launcher.hpp"
#include "swarm_simulator.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm {
namespace {

// Collisions among planes other than `except` (0: none excepted).
std::uint64_t collisions_between_others(const std::string& dir, int except) {
  const analysis::CsvTable e = analysis::read_csv(dir + "/events.csv");
  std::uint64_t n = 0;
  for (std::size_t r = 0; r < e.rows(); ++r) {
    if (e.column("event")[r] != 2) continue;
    if (e.column("plane")[r] == except || e.column("other")[r] == except) continue;
    ++n;
  }
  return n;
}

TEST(DistributedFlight, InLockstepItIsTheOneProcessSimulatorsFlight) {
  // GIVEN the 3-plane box, 20 s, seed 1, no message loss, in one process
  sim::SimConfig c = sim::SimConfig::defaults(core::default_aircraft_file());
  c.scenario.planes = 3;
  c.scenario.duration = 20.0;
  c.out_dir = fresh_dir("one_process");
  sim::run_simulation(c);
  // WHEN the same scenario flies as four processes in lockstep
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = fly_options("lockstep", 3, 20.0, "lockstep", test_domain(1));
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  // THEN the truth is the same, byte for byte: the agents are the simulator's PlanningAgents,
  // fed the same states at the same times and the same plans (in their wire form) before the
  // same control cycles.
  const std::string truth_one = read_file(c.out_dir + "/truth.csv");
  EXPECT_GT(truth_one.size(), 100000u);
  EXPECT_TRUE(truth_one == read_file(o.out_dir + "/truth.csv")) << "truth.csv differs";
  EXPECT_TRUE(read_file(c.out_dir + "/plan_knots.csv") == read_file(o.out_dir + "/plan_knots.csv"))
      << "plan_knots.csv differs";
  fs::remove_all(c.out_dir);
  fs::remove_all(o.out_dir);
}

TEST(DistributedFlight, ThreeAgentsFlyTheBoxInRealTimeWithoutCollision) {
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = fly_options("real60", 3, 60.0, "real", test_domain(2));
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  for (int e : s.agent_exits) EXPECT_EQ(e, 0);
  const std::string summary = o.out_dir + "/summary.yaml";
  EXPECT_EQ(yaml_number(summary, "collisions"), 0.0);
  EXPECT_GE(yaml_number(summary, "duration"), 59.9);
  // Every agent received at least 90 % of each peer's plans.
  for (int i = 1; i <= 3; ++i) {
    const std::string a = o.out_dir + "/agents/" + std::to_string(i) + "/summary.yaml";
    double peers_published = 0.0;
    for (int j = 1; j <= 3; ++j) {
      if (j != i) {
        peers_published += yaml_number(o.out_dir + "/agents/" + std::to_string(j) + "/summary.yaml",
                                       "plans_published");
      }
    }
    EXPECT_GE(yaml_number(a, "plans_received"), 0.9 * peers_published) << "agent " << i;
    EXPECT_GT(yaml_number(a, "solves"), 250.0) << "agent " << i;
  }
  // Deadline misses are counted and shown (the summary line says how many).
  EXPECT_NE(s.text.find("deadline misses"), std::string::npos);
  EXPECT_TRUE(core::ConfigNode::load_file(summary).has("deadline_misses"));
  EXPECT_GT(yaml_number(summary, "tracking_fraction"), 0.9);
  // Each agent, still flying when the world ended, was gone within 1 s of its SIGTERM.
  const core::ConfigNode processes =
      core::ConfigNode::load_file(o.out_dir + "/processes.yaml");
  for (int i = 1; i <= 3; ++i) {
    const double stop_s = processes["agent_" + std::to_string(i)].number("stop_seconds");
    EXPECT_GE(stop_s, 0.0) << "agent " << i << " was not stopped by the launcher";
    EXPECT_LT(stop_s, 1.0) << "agent " << i << " took too long to end";
  }
  fs::remove_all(o.out_dir);
}

TEST(DistributedFlight, AKilledAgentsPlaneFailsSafeAndTheOthersFlyOn) {
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = fly_options("kill", 3, 30.0, "real", test_domain(3));
  o.kill_agents = {{2, 12.0}};  // SIGKILL, mid-flight (the world starts at once, flies from ~1 s)
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0);
  EXPECT_EQ(s.agent_exits[1], 128 + SIGKILL);
  EXPECT_EQ(s.agent_exits[0], 0);
  EXPECT_EQ(s.agent_exits[2], 0);
  // Its plane's RC link failed safe in the world.
  EXPECT_GE(count_events(o.out_dir, 9, 2), 1u) << "no failsafe event for plane 2";
  // The others flew on without colliding with each other, and saw the peer's plans stop.
  EXPECT_EQ(collisions_between_others(o.out_dir, 2), 0u);
  const analysis::CsvTable status = analysis::read_csv(o.out_dir + "/status.csv");
  double last_1 = 0.0, last_3 = 0.0;
  for (std::size_t r = 0; r < status.rows(); ++r) {
    if (status.column("plane")[r] == 1) last_1 = status.column("t")[r];
    if (status.column("plane")[r] == 3) last_3 = status.column("t")[r];
  }
  EXPECT_GT(last_1, 25.0);
  EXPECT_GT(last_3, 25.0);
  // They reported the peer lost: two peers with plans before the kill, one once its last plan
  // had aged out of their obstacle maps.
  for (double plane : {1.0, 3.0}) {
    double before = 0.0, after = 0.0;
    for (std::size_t r = 0; r < status.rows(); ++r) {
      if (status.column("plane")[r] != plane) continue;
      const double t = status.column("t")[r];
      if (t > 6.0 && t < 10.0) before = std::max(before, status.column("peers_seen")[r]);
      if (t > 20.0) after = std::max(after, status.column("peers_seen")[r]);
    }
    EXPECT_EQ(before, 2.0) << "plane " << plane;
    EXPECT_EQ(after, 1.0) << "plane " << plane << " still sees the killed peer";
  }
  EXPECT_FALSE(fs::exists(o.out_dir + "/agents/2/summary.yaml")) << "a killed agent writes none";
  EXPECT_GT(yaml_number(o.out_dir + "/agents/1/summary.yaml", "plans_received"), 0.0);
  fs::remove_all(o.out_dir);
}

TEST(DistributedFlight, ARogueParticipantIsCountedAndIgnored) {
  const std::atomic<bool> stop{false};
  const int domain = test_domain(4);
  analysis::FlyOptions o = fly_options("rogue", 3, 25.0, "real", domain);
  // The rogue starts once the agents run (first writer of an id is the plane's own).
  const pid_t rogue = [&] {
    const pid_t pid = fork();
    if (pid == 0) {
      sleep(6);
      const double epoch = 0.0;  // its stamps are then far from the flight's clock, too
      const std::string qos = std::string(std::getenv("WINGSWARM_SOURCE_DIR") != nullptr
                                              ? std::getenv("WINGSWARM_SOURCE_DIR")
                                              : ".") +
                              "/idl/qos/wingswarm_profiles.xml";
      execl(WINGSWARM_ROGUE, WINGSWARM_ROGUE, "--domain", std::to_string(domain).c_str(),
            "--seconds", "15", "--epoch", std::to_string(epoch).c_str(), "--qos-file",
            qos.c_str(), "--profile", "wingswarm.loopback", nullptr);  // fly's, on one host
      _exit(127);
    }
    return pid;
  }();
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  const int rogue_exit = analysis::wait_child(rogue);
  std::printf("%s", s.text.c_str());
  EXPECT_EQ(rogue_exit, 0);
  ASSERT_EQ(s.world_exit, 0);
  for (int e : s.agent_exits) EXPECT_EQ(e, 0);
  EXPECT_EQ(yaml_number(o.out_dir + "/summary.yaml", "collisions"), 0.0);
  for (int i = 1; i <= 3; ++i) {
    const std::string a = o.out_dir + "/agents/" + std::to_string(i) + "/summary.yaml";
    const double refused = yaml_number(a, "plans_unknown_id") + yaml_number(a, "plans_impostor") +
                           yaml_number(a, "plans_off_time") + yaml_number(a, "plans_rejected");
    EXPECT_GT(refused, 50.0) << "agent " << i << " counted too few of the rogue's samples";
    EXPECT_GT(yaml_number(a, "plans_unknown_id"), 0.0) << "agent " << i;
    EXPECT_GT(yaml_number(a, "plans_impostor"), 0.0) << "agent " << i;
    EXPECT_GT(yaml_number(a, "solves"), 100.0) << "agent " << i;
  }
  fs::remove_all(o.out_dir);
}

TEST(DistributedFlight, AgentsBeforeTheWorldAndOneAgentTenSecondsLateAllFly) {
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = fly_options("order", 3, 15.0, "real", test_domain(5));
  o.world_delay = 3.0;
  o.agent_delays = {0.0, 0.0, 10.0};
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  for (int e : s.agent_exits) EXPECT_EQ(e, 0);
  EXPECT_EQ(yaml_number(o.out_dir + "/summary.yaml", "collisions"), 0.0);
  for (int i = 1; i <= 3; ++i) {
    EXPECT_GT(yaml_number(o.out_dir + "/agents/" + std::to_string(i) + "/summary.yaml",
                          "plans_accepted"),
              50.0)
        << "agent " << i;
  }
  fs::remove_all(o.out_dir);
}

TEST(DistributedFlight, AnAgentWhoseStateIsCutFailsSafeAndRecovers) {
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = fly_options("dropout", 1, 16.0, "real", test_domain(6));
  o.world_args = {"--dropout", "1,8,0.5"};
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0);
  const std::string a = o.out_dir + "/agents/1/summary.yaml";
  // 0.5 s without state, less the 0.1 s it waits for one: about 20 control cycles in failsafe.
  EXPECT_GE(yaml_number(a, "failsafe_cycles"), 15.0);
  EXPECT_LE(yaml_number(a, "failsafe_cycles"), 30.0);
  EXPECT_GE(count_events(o.out_dir, 9, 1), 1u) << "no failsafe event";
  // Recovered: tracking plans again after the cut, inside the geofence, not on the floor.
  const analysis::CsvTable commands = analysis::read_csv(o.out_dir + "/commands.csv");
  double last_tracking = 0.0;
  for (std::size_t r = 0; r < commands.rows(); ++r) {
    if (commands.column("mode")[r] == 1) last_tracking = commands.column("t")[r];
  }
  EXPECT_GT(last_tracking, 14.0);
  EXPECT_NE(read_file(o.out_dir + "/world_summary.yaml").find("down: false"), std::string::npos);
  fs::remove_all(o.out_dir);
}

}  // namespace
}  // namespace wingswarm
