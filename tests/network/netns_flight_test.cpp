// The swarm across a network: `wingswarm fly --hosts netns` puts the world and each agent on its
// own host (a Linux network namespace, veth links to a bridge), UDP only, and injects faults with
// nftables inside the hosts. Real processes, real DDS, real kernel networking, real time. Needs
// root (CI runs as root).

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "flight_test_support.hpp"
#include "netlab.hpp"

namespace wingswarm {
namespace {

// The namespaces of labs made by process `pid` that still exist.
std::vector<std::string> labs_of(pid_t pid) {
  std::vector<std::string> out;
  const std::string prefix = analysis::NetLab::prefix_of(pid);
  for (const std::string& ns : analysis::NetLab::existing_namespaces()) {
    if (ns.rfind(prefix, 0) == 0) out.push_back(ns);
  }
  return out;
}

analysis::FlyOptions lab_options(const std::string& name, double duration, int domain) {
  analysis::FlyOptions o = fly_options(name, 3, duration, "real", domain);
  o.hosts = "netns";
  return o;
}

// Every network test ends with nothing of its lab left: no namespace (and so no veth, bridge or
// nftables table, which live inside them).
class NetnsFlight : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0) {
      GTEST_SKIP() << "network namespaces need root";
    }
  }
  void TearDown() override {
    if (geteuid() == 0) {
      EXPECT_TRUE(labs_of(getpid()).empty()) << "a namespace was left behind";
    }
  }
};

// The per-peer loss each agent measured (sequence gaps), from its summary.yaml.
std::vector<double> measured_losses(const std::string& dir, int planes) {
  std::vector<double> out;
  for (int i = 1; i <= planes; ++i) {
    const core::ConfigNode a =
        core::ConfigNode::load_file(dir + "/agents/" + std::to_string(i) + "/summary.yaml");
    for (int j = 1; j <= planes; ++j) {
      if (j == i) continue;
      EXPECT_TRUE(a["peers"].has(std::to_string(j))) << "agent " << i << " never heard " << j;
      if (a["peers"].has(std::to_string(j))) {
        out.push_back(a["peers"][std::to_string(j)].number_or("loss", -1.0));
      }
    }
  }
  return out;
}

TEST_F(NetnsFlight, ThirtyPercentPlanLossFliesTheBoxWithoutCollision) {
  // GIVEN three agents and the world on four hosts, 30 % of every agent's incoming plan datagrams
  // dropped by nftables
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("loss30", 60.0, test_domain(11));
  o.sets.push_back("network.loss_plan=0.3");
  // WHEN they fly the 60 s box
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  // THEN no collision, and each agent measured each peer's plan loss within 10 points of 30 %
  const std::string summary = o.out_dir + "/summary.yaml";
  EXPECT_EQ(yaml_number(summary, "collisions"), 0.0);
  EXPECT_GE(yaml_number(summary, "duration"), 59.9);
  const std::vector<double> losses = measured_losses(o.out_dir, 3);
  ASSERT_EQ(losses.size(), 6u);
  for (double l : losses) EXPECT_NEAR(l, 0.3, 0.1);
  // and the network's own counters agree with what was injected
  EXPECT_NEAR(yaml_number(summary, "network_plan_dropped"), 0.3, 0.05);
  EXPECT_GT(yaml_number(summary, "network_plan_datagrams"), 1000.0);
  if (!HasFailure()) fs::remove_all(o.out_dir);
}

TEST_F(NetnsFlight, AnAgentsLinkCutForThreeSecondsFailsItSafeAndItsPeersKeepAway) {
  // GIVEN a 40 s box whose agent 2 loses its link from 15 s to 18 s of the flight
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("cut", 40.0, test_domain(12));
  o.sets.push_back("network.cut_agent=2");
  o.sets.push_back("network.cut_start=15");
  o.sets.push_back("network.cut_seconds=3");
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  EXPECT_EQ(yaml_number(o.out_dir + "/summary.yaml", "collisions"), 0.0);
  const core::ConfigNode net = core::ConfigNode::load_file(o.out_dir + "/network.yaml");
  const double down = net["cut"].number("down"), up = net["cut"].number("up");
  ASSERT_NEAR(up - down, 3.0, 0.2);
  // THEN the cut agent flew its failsafe while its state was missing
  const analysis::CsvTable c = analysis::read_csv(o.out_dir + "/agents/2/commands.csv");
  int failsafe_in_cut = 0, tracking_after = 0, throttle_after_down = 0;
  double down_at = 1e300;  // its plane on the floor, if the failsafe glide reached it
  const analysis::CsvTable events = analysis::read_csv(o.out_dir + "/events.csv");
  for (std::size_t r = 0; r < events.rows(); ++r) {
    if (events.column("event")[r] == 10.0 && events.column("plane")[r] == 2.0) {
      down_at = std::min(down_at, events.column("t")[r]);
    }
  }
  for (std::size_t r = 0; r < c.rows(); ++r) {
    const double t = c.column("t")[r];
    const bool failsafe = c.column("mode")[r] == 3.0;  // CommandMode::kFailsafe
    if (t > down + 0.3 && t < up) failsafe_in_cut += failsafe ? 1 : 0;
    if (t > up + 2.0) tracking_after += c.column("tracking")[r] != 0.0 && !failsafe ? 1 : 0;
    if (t > down_at + 0.2) throttle_after_down += c.column("throttle")[r] > 0.0 ? 1 : 0;
  }
  EXPECT_GT(failsafe_in_cut, 0) << "agent 2 never failed safe while cut";
  if (down_at < 1e300) {
    // Its plane went down (the relay's failsafe: throttle off, neutral surfaces): the agent never
    // throttles a plane that lies on the floor.
    std::printf("plane 2 went down at %.2f s (cut %.2f-%.2f s)\n", down_at, down, up);
    EXPECT_EQ(throttle_after_down, 0);
  } else {
    EXPECT_GT(tracking_after, 100) << "agent 2 did not track plans again after the cut";
  }
  // and once its link was back it heard its peers' plans again, and the world its status
  const analysis::CsvTable own_links = analysis::read_csv(o.out_dir + "/agents/2/peer_links.csv");
  int fresh_after = 0;
  for (std::size_t r = 0; r < own_links.rows(); ++r) {
    if (own_links.column("t")[r] > up + 1.0 && own_links.column("plan_age")[r] < 0.5) ++fresh_after;
  }
  EXPECT_GT(fresh_after, 20) << "agent 2 did not hear its peers after the cut";
  const analysis::CsvTable status = analysis::read_csv(o.out_dir + "/status.csv");
  int status_after = 0;
  for (std::size_t r = 0; r < status.rows(); ++r) {
    if (status.column("plane")[r] == 2.0 && status.column("t")[r] > up + 0.5) ++status_after;
  }
  EXPECT_GT(status_after, 20) << "the world did not hear agent 2 after the cut";
  // Its peers kept a growing margin from its last plan while it was silent (their status and
  // peer_links show it), and none in the flight's last 5 s: its plans came again, or its last one
  // aged out of their maps.
  const analysis::CsvTable links = analysis::read_csv(o.out_dir + "/peer_links.csv");
  double margin_in_cut = 0.0, margin_late = 0.0, last_t = 0.0;
  for (std::size_t r = 0; r < links.rows(); ++r) last_t = std::max(last_t, links.column("t")[r]);
  for (std::size_t r = 0; r < links.rows(); ++r) {
    if (links.column("peer")[r] != 2.0) continue;
    const double t = links.column("t")[r];
    if (t > down + 0.6 && t < up) margin_in_cut = std::max(margin_in_cut, links.column("margin")[r]);
    if (t > last_t - 5.0) margin_late = std::max(margin_late, links.column("margin")[r]);
  }
  EXPECT_GT(margin_in_cut, 0.1);
  EXPECT_EQ(margin_late, 0.0);
  if (!HasFailure()) fs::remove_all(o.out_dir);
}

TEST_F(NetnsFlight, WithoutMulticastInitialPeersFormTheSwarm) {
  // GIVEN hosts without a multicast route, every multicast datagram dropped, each process told the
  // other hosts' addresses
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("peers", 20.0, test_domain(13));
  o.multicast = false;
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  // THEN the swarm forms (the world only starts when every agent has matched every peer) and flies
  ASSERT_EQ(s.world_exit, 0) << read_file(o.out_dir + "/world.log");
  const std::string summary = o.out_dir + "/summary.yaml";
  EXPECT_GE(yaml_number(summary, "duration"), 19.9);
  EXPECT_EQ(yaml_number(summary, "collisions"), 0.0);
  EXPECT_GT(yaml_number(summary, "least_plan_share"), 0.9);
  // and multicast was tried and dropped on every host
  const core::ConfigNode net = core::ConfigNode::load_file(o.out_dir + "/network.yaml");
  EXPECT_EQ(net.string("discovery"), "initial_peers");
  // Merging again (wingswarm merge on a merged folder) changes nothing.
  const std::string events = read_file(o.out_dir + "/events.csv");
  analysis::merge_distributed_run(o.out_dir);
  EXPECT_EQ(read_file(o.out_dir + "/events.csv"), events);
  for (const char* host : {"world", "1", "2", "3"}) {
    EXPECT_GT(net["counters"][host].number("multicast_out_dropped"), 0.0) << host;
  }
  if (!HasFailure()) fs::remove_all(o.out_dir);
}

TEST_F(NetnsFlight, AnInterruptedOrKilledLauncherLeavesNoNamespace) {
  const std::string dir = fresh_dir("interrupted");
  for (const int sig : {SIGINT, SIGKILL}) {
    fs::remove_all(dir);
    // GIVEN `wingswarm fly --hosts netns` in flight
    const pid_t pid = analysis::spawn_process(
        {WINGSWARM_TOOL, "fly", "--hosts", "netns", "--planes", "2", "--duration", "60", "--domain",
         std::to_string(test_domain(14)), "--out", dir, "--no-report", "--no-progress"},
        dir + ".log");
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (labs_of(pid).size() < 4 && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_EQ(labs_of(pid).size(), 4u) << read_file(dir + ".log");  // bridge, world, 2 agents
    std::this_thread::sleep_for(std::chrono::seconds(3));
    // WHEN it is interrupted (it removes its lab itself) or killed (the next lab removes it)
    kill(pid, sig);
    analysis::wait_child(pid);
    if (sig == SIGKILL) {
      EXPECT_EQ(analysis::NetLab::remove_stale_labs(), 4);
    }
    // THEN none of its namespaces remains, nor any process that ran in them
    EXPECT_TRUE(labs_of(pid).empty()) << "signal " << sig;
    EXPECT_EQ(std::system("pgrep -f 'wingswarm-(agent|world) .*wingswarm_net_interrupted' "
                          ">/dev/null"), 256)
        << "a flight process outlived its lab (signal " << sig << ")";
  }
  fs::remove_all(dir);
  fs::remove(dir + ".log");
}

TEST(NetlabRules, PlanLossCountsThenDropsOnlyDdsUserDataFromPeers) {
  agent::NetworkSettings n;
  n.loss_plan = 0.3;
  n.loss_state = 0.1;
  const analysis::HostAddresses a{"10.77.0.1", {"10.77.0.2", "10.77.0.3", "10.77.0.4"}, 1};
  const std::string rules = analysis::host_ruleset(n, a, 2, false);
  // The peers are agents 1 and 3; user data of domain 1 is on odd ports from 7661.
  EXPECT_NE(rules.find("ip saddr { 10.77.0.2, 10.77.0.4 } udp dport 7661-7899 udp dport & 1 == 1 "
                       "counter comment \"plan_in_seen\""),
            std::string::npos)
      << rules;
  EXPECT_NE(rules.find("numgen random mod 10000 < 3000 counter drop comment \"plan_in_dropped\""),
            std::string::npos);
  EXPECT_NE(rules.find("ip saddr 10.77.0.1 udp dport"), std::string::npos);
  EXPECT_EQ(rules.find("chain output"), std::string::npos);  // loss on receipt only
  // A host not selected gets nothing; the world's host only the multicast block.
  n.loss_agents = "1,3";
  EXPECT_EQ(analysis::host_ruleset(n, a, 2, false), "");
  EXPECT_EQ(analysis::host_ruleset(n, a, 0, false), "");
  EXPECT_NE(analysis::host_ruleset(n, a, 0, true).find("ip daddr 224.0.0.0/4 counter drop"),
            std::string::npos);
  EXPECT_THROW(analysis::host_ruleset(n, {"10.77.0", {}, 0}, 1, false), std::invalid_argument);
}

TEST(NetlabRules, CountersAreReadFromNftsListing) {
  const std::string listing =
      "\t\tip saddr { 10.77.0.2 } udp dport 7411-7649 udp dport & 1 == 1 counter packets 200 bytes "
      "123 comment \"plan_in_seen\"\n"
      "\t\tip saddr { 10.77.0.2 } udp dport 7411-7649 udp dport & 1 == 1 numgen random mod 10000 < "
      "3000 counter packets 61 bytes 40 drop comment \"plan_in_dropped\"\n";
  const auto c = analysis::parse_rule_counters(listing);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.at("plan_in_seen"), 200u);
  EXPECT_EQ(c.at("plan_in_dropped"), 61u);
}

}  // namespace
}  // namespace wingswarm
