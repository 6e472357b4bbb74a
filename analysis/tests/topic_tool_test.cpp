// `wingswarm topic` against the real processes of a swarm, each a DDS participant of its own, on
// a DDS domain of this test's own:
// - the mocap gateway (wingswarm-mocap) fed a known trajectory by a test NatNet server over UDP:
//   echo prints every sample it publishes with the values of the frames sent, as text and CSV;
//   hz reports its 100 Hz; list names the topic, its type and its writer; record writes a run
//   folder of the lab (no agents) whose truth is the trajectory;
// - a distributed flight (wingswarm-world and two agents, wingswarm fly): record writes a run
//   folder the analysis reads, whose truth is the world's to the mocap noise, and which
//   `wingswarm report` turns into a report.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "child_process.hpp"
#include "csv_table.hpp"
#include "gateway_test_support.hpp"
#include "run_folder_reader.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;
namespace mt = mocap::testing;
constexpr core::AgentId kAgent = 31;  // rigid body 1 of the NatNet server

std::string tool() { return WINGSWARM_TOOL; }
std::string domain_text(int offset) { return std::to_string(mt::test_domain() + offset); }

std::string fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("wingswarm_topic_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  return d.string();
}

std::string gateway_config(std::uint16_t port) {
  std::ostringstream o;
  o << "source: natnet\n"
    << "natnet: {server_address: 127.0.0.1, command_port: " << port
    << ", local_address: 127.0.0.1, multicast: false}\n"
    << "axes: {up: y}\nframe_rate: 100\n"
    << "dds: {domain_id: " << mt::test_domain() << ", participant_name: lab_mocap}\n"
    << "planes:\n  - {agent_id: " << kAgent << ", rigid_body_id: 1}\n";
  return o.str();
}

TEST(TopicTool, EchoHzAndListShowWhatTheMocapGatewayPublishes) {
  // GIVEN the mocap gateway publishing a known trajectory
  mt::NatNetServerOptions options;
  options.send_junk = false;
  mt::Trajectory trajectory;
  mt::NatNetTestServer server(options, {{1, "Alpha", trajectory}});
  const std::string dir = fresh_dir("echo");
  fs::create_directories(dir);
  mt::GatewayProcess gateway(gateway_config(server.command_port()), dir + "/gateway.log", 0.5);
  const std::string d = domain_text(0);

  // WHEN echo (CSV, then text), hz and list run as processes of their own, side by side
  const pid_t echo_csv =
      spawn_process({tool(), "topic", "echo", "state", "--domain", d, "--id",
                     std::to_string(kAgent), "--csv", "--count", "200", "--duration", "30"},
                    dir + "/echo.csv");
  const pid_t echo_text = spawn_process({tool(), "topic", "echo", "rt/wingswarm/state", "--domain",
                                         d, "--count", "20", "--duration", "30"},
                                        dir + "/echo.txt");
  const pid_t hz = spawn_process(
      {tool(), "topic", "hz", "state", "--domain", d, "--duration", "4", "--window", "2"},
      dir + "/hz.txt");
  const pid_t list =
      spawn_process({tool(), "topic", "list", "--domain", d, "--duration", "3"}, dir + "/list.txt");
  // A lab's recording: the mocap gateway alone, no agents.
  const pid_t record = spawn_process(
      {tool(), "topic", "record", "--domain", d, "--duration", "3", "--out", dir + "/lab"},
      dir + "/record.txt");
  EXPECT_EQ(wait_child(echo_csv), 0);
  EXPECT_EQ(wait_child(echo_text), 0);
  EXPECT_EQ(wait_child(hz), 0);
  EXPECT_EQ(wait_child(list), 0);
  EXPECT_EQ(wait_child(record), 0) << mt::read_text(dir + "/record.txt");
  EXPECT_EQ(gateway.stop(), 0);
  server.stop();

  // THEN every CSV row is a sample of a frame the server sent, with that frame's values
  const CsvTable rows =
      read_csv(dir + "/echo.csv",
               {{"stamp", "agent_id", "frame_number", "x", "y", "z", "yaw", "quality"}, {}});
  ASSERT_EQ(rows.rows(), 200u);
  std::size_t checked = 0;
  for (std::size_t r = 0; r < rows.rows(); ++r) {
    EXPECT_EQ(rows.column("agent_id")[r], kAgent);
    const auto sent = server.frame(static_cast<std::uint64_t>(rows.column("frame_number")[r]));
    ASSERT_TRUE(sent) << "row " << r;
    const Eigen::Vector3d p(rows.column("x")[r], rows.column("y")[r], rows.column("z")[r]);
    // 9 significant digits, as the run folder writes numbers. A stale sample (a loaded machine
    // held the stream back) carries the last pose too, but the time the silence was noticed.
    EXPECT_LT((p - mt::natnet_wire_position(trajectory, sent->tau)).norm(), 1e-7) << "row " << r;
    const double quality = rows.column("quality")[r];
    if (quality != 0.0 && quality != 4.0) continue;
    EXPECT_NEAR(rows.column("stamp")[r], sent->frame_time, 0.002)
        << "row " << r << "\n" << mt::read_text(dir + "/gateway.log");
    ++checked;
  }
  EXPECT_GE(checked, 190u) << "valid samples among the 200";
  // Readable lines name the topic and the quality.
  const std::string text = mt::read_text(dir + "/echo.txt");
  EXPECT_EQ(mt::count_lines(text, "state stamp="), 20u) << text;
  EXPECT_GE(mt::count_lines(text, "quality=valid(0)"), 15u) << text;
  // hz: about 100 Hz for the agent, in each window and in total.
  const std::string rates = mt::read_text(dir + "/hz.txt");
  std::istringstream lines(rates);
  int totals = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("total state id " + std::to_string(kAgent) + ":", 0) != 0) continue;
    const double rate = std::stod(line.substr(line.find(':') + 1));
    EXPECT_GT(rate, 90.0) << line;
    EXPECT_LT(rate, 110.0) << line;
    ++totals;
  }
  EXPECT_EQ(totals, 1) << rates;
  // list: the state topic, its type and the gateway's participant as its writer.
  const std::string topics = mt::read_text(dir + "/list.txt");
  EXPECT_EQ(mt::count_lines(topics, "rt/wingswarm/state"), 1u) << topics;
  const auto state_line = topics.substr(topics.find("rt/wingswarm/state"));
  EXPECT_NE(state_line.substr(0, state_line.find('\n')).find("writers: lab_mocap"),
            std::string::npos)
      << topics;
  EXPECT_NE(topics.find("rt/wingswarm/command"), std::string::npos) << "every swarm topic listed";
  // record: the analysis reads the lab's recording; its truth is the trajectory on a 50 Hz grid.
  RunFolder lab;
  ASSERT_NO_THROW(lab = read_run_folder(dir + "/lab")) << mt::read_text(dir + "/record.txt");
  ASSERT_EQ(lab.flight.planes.size(), 1u);
  EXPECT_EQ(lab.flight.planes[0].plane, kAgent);
  EXPECT_GE(lab.flight.planes[0].t.size(), 100u) << "about 3 s at 50 Hz";
  for (std::size_t i = 0; i < lab.flight.planes[0].t.size(); ++i) {
    const double tau = lab.flight.planes[0].t[i] - server.start_time();
    // Linear between frames 10 ms apart on a 3 m circle at 2 rad/s: within 2 mm of the curve.
    EXPECT_LT((lab.flight.planes[0].x[i].head<3>() - trajectory.p_W(tau)).norm(), 0.004)
        << "t " << lab.flight.planes[0].t[i];
  }
  fs::remove_all(dir);
}

// The world's truth at time t (linear between its rows), for one plane.
Eigen::Vector3d truth_at(const CsvTable& truth, double plane, double t) {
  const auto& ts = truth.column("t");
  const auto& ps = truth.column("plane");
  std::size_t before = truth.rows(), after = truth.rows();
  for (std::size_t r = 0; r < truth.rows(); ++r) {
    if (ps[r] != plane) continue;
    if (ts[r] <= t) before = r;
    if (ts[r] >= t) {
      after = r;
      break;
    }
  }
  if (before == truth.rows() || after == truth.rows()) {
    return Eigen::Vector3d::Constant(NAN);
  }
  const auto at = [&](std::size_t r) {
    return Eigen::Vector3d(truth.column("x")[r], truth.column("y")[r], truth.column("z")[r]);
  };
  const double u = ts[after] > ts[before] ? (t - ts[before]) / (ts[after] - ts[before]) : 0.0;
  return at(before) + u * (at(after) - at(before));
}

TEST(TopicTool, RecordOfADistributedFlightIsARunFolderTheAnalysisReads) {
  // GIVEN a distributed flight (world and two agents, real time) on a domain of its own
  const std::string flight = fresh_dir("flight");
  const std::string recording = fresh_dir("record");
  const std::string d = domain_text(1);
  // WHEN record listens from before the flight starts to after it ends
  const pid_t record = spawn_process({tool(), "topic", "record", "--domain", d, "--profile",
                                      "wingswarm.loopback", "--duration", "22", "--out", recording},
                                     flight + ".record.log");
  const int fly = wait_child(
      spawn_process({tool(), "fly", "--planes", "2", "--duration", "8", "--clock", "real",
                     "--domain", d, "--no-report", "--no-progress", "--out", flight},
                    flight + ".fly.log"));
  ASSERT_EQ(fly, 0) << mt::read_text(flight + ".fly.log");
  ASSERT_EQ(wait_child(record), 0) << mt::read_text(flight + ".record.log");

  // THEN the analysis reads the recording as a run folder
  RunFolder run;
  ASSERT_NO_THROW(run = read_run_folder(recording)) << mt::read_text(flight + ".record.log");
  ASSERT_EQ(run.flight.planes.size(), 2u);
  EXPECT_GE(run.flight.planes[0].t.size(), 300u) << "8 s at 50 Hz";
  EXPECT_GT(run.plans.size(), 10u) << "the agents' plans, from the trajectory topic";
  // ... and its truth is the world's, to the mocap noise, at the same swarm times
  const CsvTable world = read_csv(flight + "/truth.csv", {{"t", "plane", "x", "y", "z"}, {}});
  std::size_t compared = 0;
  for (const auto& track : run.flight.planes) {
    for (std::size_t i = 0; i < track.t.size(); i += 10) {
      const Eigen::Vector3d p = truth_at(world, track.plane, track.t[i]);
      if (!p.allFinite()) continue;
      EXPECT_LT((track.x[i].head<3>() - p).norm(), 0.05)
          << "plane " << track.plane << " t " << track.t[i];
      ++compared;
    }
  }
  EXPECT_GE(compared, 50u);
  // Every topic the flight used is in its own table.
  for (const char* table : {"bus_state", "bus_command", "bus_trajectory", "bus_status"}) {
    const CsvTable t = read_csv(recording + "/" + table + ".csv", {{"t_receipt"}, {}});
    EXPECT_GT(t.rows(), 10u) << table;
  }
  // `wingswarm report` makes its report from it.
  EXPECT_NO_THROW(run_capture({tool(), "report", recording, "--data-only"}));
  fs::remove_all(flight);
  fs::remove_all(recording);
  fs::remove(flight + ".fly.log");
  fs::remove(flight + ".record.log");
}

}  // namespace
}  // namespace wingswarm::analysis
