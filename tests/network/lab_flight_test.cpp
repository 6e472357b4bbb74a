// The whole chain in the loop: wingswarm-world --io lab plays Motive (NatNet over UDP) and a PPM
// relay per plane (MSP on a pty), and the exact processes of a real flight fly: wingswarm-mocap,
// and per plane wingswarm-agent and rc_gateway, with the shipped config/lab-sim files (ports
// moved to the test's own). Real processes, real sockets, real ptys, real time.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "flight_test_support.hpp"
#include "surface_steps.hpp"
#include "swarm_launcher.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "world.hpp"

namespace wingswarm {
namespace {

// The shipped lab folder with the NatNet command port moved to one of this test's own.
std::string lab_copy(const std::string& name) {
  const fs::path dir = fs::path(fresh_dir("lab_config_" + name));
  fs::create_directories(dir);
  const std::string port = std::to_string(20000 + (getpid() * 13) % 20000);
  for (const auto& e : fs::directory_iterator(analysis::default_lab_dir())) {
    std::string text = read_file(e.path().string());
    for (std::size_t at = text.find("command_port: 1510"); at != std::string::npos;
         at = text.find("command_port: 1510", at)) {
      text.replace(at, 18, "command_port: " + port);
    }
    std::ofstream(dir / e.path().filename()) << text;
  }
  return dir.string();
}

analysis::FlyOptions lab_options(const std::string& name, int planes, double duration, int domain) {
  analysis::FlyOptions o = fly_options(name, planes, duration, "real", domain);
  o.io = "lab";
  o.lab_dir = lab_copy(name);
  o.mocap_exe = WINGSWARM_MOCAP;
  o.rc_gateway_exe = WINGSWARM_RC_GATEWAY;
  o.tool_exe = WINGSWARM_TOOL;
  return o;
}

// The flight's start on the swarm clock: the world's first truth row.
double flight_start(const std::string& dir) {
  return analysis::read_csv(dir + "/truth.csv").column("t").front();
}

struct PlaneCommands {
  std::size_t tracking = 0, failsafe = 0, total = 0, within = 0, errors = 0;
};
// Per plane, the agent's commands in [from, to) on the swarm clock.
std::map<int, PlaneCommands> commands_between(const std::string& dir, double from, double to,
                                              double rho) {
  const analysis::CsvTable c = analysis::read_csv(dir + "/commands.csv");
  std::map<int, PlaneCommands> out;
  for (std::size_t r = 0; r < c.rows(); ++r) {
    const double t = c.column("t")[r];
    if (t < from || t >= to) continue;
    PlaneCommands& p = out[static_cast<int>(c.column("plane")[r])];
    ++p.total;
    if (c.column("mode")[r] == 1.0) ++p.tracking;
    if (c.column("mode")[r] == 3.0) ++p.failsafe;
    if (c.column("tracking")[r] != 0.0) {
      ++p.errors;
      if (c.column("tracking_error")[r] < rho) ++p.within;
    }
  }
  return out;
}

std::string logs(const std::string& dir) {
  std::string s = "--- world.log\n" + read_file(dir + "/world.log") + "--- mocap.log\n" +
                  read_file(dir + "/mocap.log");
  for (int i = 1; i <= 3; ++i) {
    s += "--- rc_gateway_" + std::to_string(i) + ".log\n" +
         read_file(dir + "/rc_gateway_" + std::to_string(i) + ".log");
  }
  return s;
}

TEST(LabFlight, ThreePlanesFlyTheBoxThroughTheWholeChain) {
  // GIVEN the 3-plane box for 30 s, every real process at the lab's interfaces
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("box3", 3, 30.0, test_domain(31));
  // WHEN it flies
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << logs(o.out_dir);
  for (int e : s.agent_exits) EXPECT_EQ(e, 0);
  for (int e : s.gateway_exits) EXPECT_EQ(e, 0) << logs(o.out_dir);
  const std::string summary = o.out_dir + "/summary.yaml";
  // THEN no collision, tracking within rho for at least 95 % of samples
  EXPECT_EQ(yaml_number(summary, "collisions"), 0.0);
  EXPECT_GE(yaml_number(summary, "duration"), 29.9);
  EXPECT_GE(yaml_number(summary, "tracking_fraction"), 0.95);
  // AND every plane was armed at its relay and flew its own pattern, tracking its own plans
  const core::ConfigNode world = core::ConfigNode::load_file(o.out_dir + "/world_summary.yaml");
  const core::ConfigNode relays = world["lab"]["relays"];
  ASSERT_EQ(relays.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(relays.at(i).boolean_or("ever_armed", false)) << "relay " << i + 1;
    EXPECT_GT(relays.at(i).number("frames"), 1200.0) << "relay " << i + 1;  // 50 Hz for 30 s
    EXPECT_EQ(relays.at(i).number("failsafe_events"), 0.0) << "relay " << i + 1;
  }
  const double t0 = flight_start(o.out_dir);
  const auto planes = commands_between(o.out_dir, t0 + 3.0, t0 + 30.0, 0.35);
  ASSERT_EQ(planes.size(), 3u);
  // (Not every interval: on a loaded machine a plane whose solves come late flies its fallback
  // for a few of them.)
  for (const auto& [id, p] : planes) {
    EXPECT_GT(p.tracking, 0.8 * static_cast<double>(p.total)) << "plane " << id;
    EXPECT_GT(p.within, 0.9 * static_cast<double>(p.errors)) << "plane " << id;
  }
  // AND each stage recorded what it saw: frames sent, states published, MSP frames received
  EXPECT_GT(analysis::read_csv(o.out_dir + "/natnet_frames.csv").rows(), 8000u);
  EXPECT_GT(analysis::read_csv(o.out_dir + "/lab_states.csv").rows(), 8000u);
  // AND the chain's latency was measured on most of the commands that changed the pulses
  const double samples = yaml_number(summary, "chain_latency_samples");
  EXPECT_GT(samples, 0.8 * yaml_number(summary, "chain_latency_candidates"));
  EXPECT_GT(samples, 1000.0);
  EXPECT_GT(yaml_number(summary, "chain_latency_median"), 0.0);
  // (A bound on a stage stuck or a wrong match, not on the machine's load: a shared 2-core
  // machine measured 33-123 ms, docs/performance.md.)
  EXPECT_LT(yaml_number(summary, "chain_latency_p99"), 0.25);
  if (!::testing::Test::HasFailure()) {  // kept for a look otherwise
    fs::remove_all(o.out_dir);
    fs::remove_all(o.lab_dir);
  }
}

// An angle at time t, from rows (t, angle) sorted by time: the mean of the rows within 25 ms
// (the mocap's noise averaged over five frames); NaN if none.
double angle_at(const std::vector<std::pair<double, double>>& rows, double t) {
  double sum = 0.0;
  int n = 0;
  for (const auto& [ti, a] : rows) {
    if (std::abs(ti - t) <= 0.025) {
      sum += a;
      ++n;
    }
  }
  return n > 0 ? sum / n : std::nan("");
}

// A step's response on one axis: the mean rate of its angle over the step (and 0.1 s after, for
// the chain's latency) less its mean rate over as long before it [rad/s]. From angles, not
// from the differentiated rates: the mocap's attitude noise makes those too noisy to compare.
double step_response(const std::vector<std::pair<double, double>>& angle, double t0, double hold) {
  const double w = hold + 0.1;
  return (angle_at(angle, t0 + w) - 2.0 * angle_at(angle, t0) + angle_at(angle, t0 - w)) / w;
}

TEST(LabFlight, SurfaceStepsMoveThePlaneAsTheyDoInTheOneProcessWorld) {
  // GIVEN one plane commanded by `wingswarm steps` through rc_gateway and the relay on its pty;
  // its states come back from Motive's stream through the mocap gateway
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("steps", 1, 7.0, test_domain(32));
  o.surface_steps = true;
  // The trimmed plane, thrown level and calm: open loop it must stay up for the whole test.
  for (const char* set : {"world.model_error=0", "world.gust_sigma=0",
                          "world.launch_attitude_noise=0", "world.launch_speed_noise=0"}) {
    o.sets.push_back(set);
  }
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << logs(o.out_dir);
  analysis::SurfaceStepSettings steps;  // the tool's defaults
  const analysis::CsvTable sent = analysis::read_csv(o.out_dir + "/steps.csv");
  std::map<int, double> chain_start;  // surface -> the first command of its step [swarm s]
  for (std::size_t r = 0; r < sent.rows(); ++r) {
    const int f = static_cast<int>(sent.column("surface")[r]);
    if (f != 0 && chain_start.count(f) == 0) chain_start[f] = sent.column("t")[r];
  }
  ASSERT_EQ(chain_start.size(), 3u);
  const analysis::CsvTable st = analysis::read_csv(o.out_dir + "/lab_states.csv");
  const char* angle[3] = {"roll", "pitch", "yaw"};
  std::vector<std::pair<double, double>> chain_angle[3];
  for (std::size_t r = 0; r < st.rows(); ++r) {
    if (st.column("quality")[r] != 0.0) continue;
    for (int a = 0; a < 3; ++a) {
      chain_angle[a].push_back({st.column("stamp")[r], st.column(angle[a])[r]});
    }
  }

  // AND the same steps in the one-process world (same scenario file, same truth model): the
  // sequence from its arming on (the chain's plane flew its trimmed throw until then), applied
  // at the control period
  const agent::SwarmConfig config = agent::load_swarm_config(o.out_dir + "/config.yaml");
  const core::FlightModel nominal(core::load_aircraft(config.aircraft_file));
  sim::World world(config, nominal, nullptr);
  const core::ActuatorCommand trim = analysis::cruise_trim(config);
  const double dt = world.step(), period = config.agent.controller.control_period;
  const int every = static_cast<int>(std::lround(period / dt));
  std::vector<std::pair<double, double>> ref_angle[3];
  for (long k = 0; k * dt < analysis::step_start(steps, analysis::StepSurface::kRudder) + 1.0;
       ++k) {
    const double t = steps.disarmed + k * dt;
    if (k % every == 0) {
      core::ActuatorCommand c = analysis::step_command(steps, trim, t).command;
      c.agent_id = 1;
      world.apply(0, c, period);
      for (int a = 0; a < 3; ++a) ref_angle[a].push_back({t, world.truth(0)(core::ix::kRoll + a)});
    }
    world.integrate();
  }

  // THEN each surface's step moves its own axis the same way in both: aileron the roll rate,
  // elevator the pitch rate, rudder the yaw rate (ZYX Euler angles of B: x forward, y left, z up)
  const analysis::StepSurface surfaces[3] = {analysis::StepSurface::kAileron,
                                             analysis::StepSurface::kElevator,
                                             analysis::StepSurface::kRudder};
  for (int a = 0; a < 3; ++a) {
    const double c0 = chain_start.at(a + 1);
    const double r0 = analysis::step_start(steps, surfaces[a]);
    const double chain = step_response(chain_angle[a], c0, steps.hold);
    const double ref = step_response(ref_angle[a], r0, steps.hold);
    std::printf("%s step: %s rate change %.3f rad/s through the chain, %.3f in one process\n",
                a == 0   ? "aileron"
                : a == 1 ? "elevator"
                         : "rudder",
                angle[a], chain, ref);
    ASSERT_TRUE(std::isfinite(chain) && std::isfinite(ref)) << logs(o.out_dir);
    EXPECT_GT(std::abs(ref), 0.1) << "the step must move its axis to be a test of its sign";
    EXPECT_EQ(std::signbit(chain), std::signbit(ref)) << angle[a];
    EXPECT_GT(std::abs(chain), 0.3 * std::abs(ref)) << angle[a];
    EXPECT_LT(std::abs(chain), 3.0 * std::abs(ref)) << angle[a];
  }
  if (!::testing::Test::HasFailure()) {  // kept for a look otherwise
    fs::remove_all(o.out_dir);
    fs::remove_all(o.lab_dir);
  }
}

TEST(LabFlight, AMotiveRestartAndADeadSerialLineFailSafeWhereTheyShouldAndTheRestFliesOn) {
  // GIVEN the 3-plane box for 24 s through the whole chain, WHEN Motive restarts (frame counter
  // reset) at 8 s and plane 3's serial line dies at 14 s
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("faults", 3, 24.0, test_domain(33));
  o.world_args = {"--natnet-restart", "8", "--close-pty", "3,14"};
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << logs(o.out_dir);
  const double t0 = flight_start(o.out_dir);
  // THEN no collision: the others avoid plane 3 as it glides down
  EXPECT_EQ(yaml_number(o.out_dir + "/summary.yaml", "collisions"), 0.0);
  // AND after Motive's restart the gateway takes the new frame counter and every plane tracks
  const core::ConfigNode world = core::ConfigNode::load_file(o.out_dir + "/world_summary.yaml");
  EXPECT_EQ(world["lab"].number("natnet_restarts"), 1.0);
  const analysis::CsvTable st = analysis::read_csv(o.out_dir + "/lab_states.csv");
  std::map<int, std::size_t> valid_after_restart;
  for (std::size_t r = 0; r < st.rows(); ++r) {
    const double stamp = st.column("stamp")[r];
    if (stamp > t0 + 9.0 && stamp < t0 + 13.0 && st.column("quality")[r] == 0.0) {
      EXPECT_LT(st.column("frame")[r], 600.0);  // counted from the restart
      ++valid_after_restart[static_cast<int>(st.column("plane")[r])];
    }
  }
  const auto restarted = commands_between(o.out_dir, t0 + 12.5, t0 + 13.95, 0.35);
  for (int id = 1; id <= 3; ++id) {
    EXPECT_GT(valid_after_restart[id], 250u) << "plane " << id;
    EXPECT_GT(restarted.at(id).tracking, 0.9 * static_cast<double>(restarted.at(id).total))
        << "plane " << id;
  }
  // AND with its line dead, plane 3's relay fails safe within its 300 ms (and only it)
  const analysis::CsvTable ev = analysis::read_csv(o.out_dir + "/world_events.csv");
  bool relay3 = false;
  for (std::size_t r = 0; r < ev.rows(); ++r) {
    if (ev.column("event")[r] != 9.0) continue;
    const int plane = static_cast<int>(ev.column("plane")[r]);
    const double t = ev.column("t")[r] - t0;
    EXPECT_EQ(plane, 3) << "a relay failed safe at " << t << " s";
    if (plane == 3 && t >= 14.0 && t < 14.0 + 0.3 + 0.05) relay3 = true;
  }
  EXPECT_TRUE(relay3);
  // AND the others fly on, tracking their plans
  const auto last = commands_between(o.out_dir, t0 + 15.0, t0 + 24.0, 0.35);
  for (int id = 1; id <= 2; ++id) {
    EXPECT_GT(last.at(id).tracking, 0.9 * static_cast<double>(last.at(id).total)) << "plane " << id;
    EXPECT_GT(last.at(id).within, 0.85 * static_cast<double>(last.at(id).errors)) << "plane " << id;
  }
  if (!::testing::Test::HasFailure()) {  // kept for a look otherwise
    fs::remove_all(o.out_dir);
    fs::remove_all(o.lab_dir);
  }
}

TEST(LabFlight, ANatNetBlackoutOfHalfASecondFailsSafeAndEveryPlaneRecovers) {
  // GIVEN the 3-plane box for 16 s through the whole chain, WHEN the NatNet stream stops for
  // 0.5 s at 8 s
  const std::atomic<bool> stop{false};
  analysis::FlyOptions o = lab_options("blackout", 3, 16.0, test_domain(34));
  o.world_args = {"--natnet-pause", "8,0.5"};
  const analysis::FlySummary s = analysis::fly_distributed(o, stop);
  std::printf("%s", s.text.c_str());
  ASSERT_EQ(s.world_exit, 0) << logs(o.out_dir);
  const double t0 = flight_start(o.out_dir);
  // THEN in the stream's silence every agent coasts on its plan, then fails safe, drops its plan
  // and shares its glide; when the stream is back it replans at once and tracks again; no
  // collision
  EXPECT_EQ(yaml_number(o.out_dir + "/summary.yaml", "collisions"), 0.0);
  const auto silence = commands_between(o.out_dir, t0 + 8.0, t0 + 9.0, 0.35);
  const auto after = commands_between(o.out_dir, t0 + 9.5, t0 + 15.95, 0.35);
  for (int id = 1; id <= 3; ++id) {
    const std::string agent = o.out_dir + "/agents/" + std::to_string(id) + "/summary.yaml";
    EXPECT_GT(silence.at(id).failsafe, 5u) << "plane " << id;
    EXPECT_GE(yaml_number(agent, "failsafe_coast_cycles"), 5.0) << "plane " << id;
    EXPECT_GE(yaml_number(agent, "failsafe_plans_dropped"), 1.0) << "plane " << id;
    EXPECT_GE(yaml_number(agent, "failsafe_resumes"), 1.0) << "plane " << id;
    EXPECT_GE(yaml_number(agent, "fallback_plans_shared"), 2.0) << "plane " << id;
    EXPECT_GT(after.at(id).tracking, 0.9 * static_cast<double>(after.at(id).total))
        << "plane " << id;
  }
  if (!::testing::Test::HasFailure()) {  // kept for a look otherwise
    fs::remove_all(o.out_dir);
    fs::remove_all(o.lab_dir);
  }
}

}  // namespace
}  // namespace wingswarm
