// The chain's latency from a lab run folder's tables: a synthetic flight whose every stage time is
// known, with a Motive restart (frame numbers reused), a repeated command and a lost one.

#include "chain_latency.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "wingswarm/rc/channel_map.hpp"
#include "wingswarm/rc/gateway_settings.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;

std::string row(std::initializer_list<double> v) {
  std::string s;
  char b[32];
  for (double x : v) {
    std::snprintf(b, sizeof b, "%.9g", x);
    if (!s.empty()) s += ',';
    s += b;
  }
  return s + "\n";
}

TEST(ChainLatency, EachCommandIsTracedFromItsPoseToItsFrameAtTheRelay) {
  // GIVEN plane 1 of the lab-sim set: frames at 100 Hz (sent 1 ms after the pose was true, the
  // state received 0.5 ms later), a command 4 ms after each second frame from that frame's state,
  // at the relay 13 ms after the command; Motive restarts after 20 frames (numbers from 0 again)
  const fs::path dir = fs::temp_directory_path() / ("wingswarm_chain_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string rc_file = std::string(WINGSWARM_LAB_SIM_DIR) + "/rc_gateway_1.yaml";
  std::ofstream(dir / "lab.yaml") << "relays:\n  - {plane: 1, rc_gateway: " << rc_file << "}\n";
  const rc::ChannelMap map(rc::load_gateway_settings(rc_file).calibration);
  std::ofstream frames(dir / "natnet_frames.csv"), states(dir / "lab_states.csv"),
      estimates(dir / "estimates.csv"), commands(dir / "commands.csv"), relay(dir / "relay.csv");
  frames << "t_true,t_sent,frame,plane\n";
  states << "t_receipt,plane,stamp,frame,quality\n";
  estimates << "t,plane,stamp\n";
  commands << "t,plane,armed,aileron,elevator,rudder,throttle\n";
  relay << "t,plane,state,ch1,ch2,ch3,ch4,ch5,ch6,ch7,ch8\n";
  const int kFrames = 40;
  for (int k = 0; k < kFrames; ++k) {
    const double t = 100.0 + 0.01 * k;
    const int number = k < 20 ? k : k - 20;  // the restart
    frames << row({t, t + 0.001, static_cast<double>(number), 1});
    states << row({t + 0.0015, 1, t, static_cast<double>(number), 0});
    if (k % 2 != 0) continue;
    const int j = k / 2;
    core::ActuatorCommand c;
    c.armed = true;
    c.throttle = 0.5;
    // Command 5 repeats command 4 (not traced); command 7 never reaches the relay (unmatched).
    c.aileron = 0.01 * (j == 5 ? 4 : j);
    const double t_c = t + 0.004;
    estimates << row({t_c, 1, t});
    commands << row({t_c, 1, 1, c.aileron, c.elevator, c.rudder, c.throttle});
    if (j == 5 || j == 7) continue;
    const auto p = map.map(c);
    ASSERT_TRUE(p);
    relay << row({t_c + 0.013, 1, 1, static_cast<double>((*p)[0]), static_cast<double>((*p)[1]),
                  static_cast<double>((*p)[2]), static_cast<double>((*p)[3]),
                  static_cast<double>((*p)[4]), 0, 0, 0});
  }
  for (std::ofstream* f : {&frames, &states, &estimates, &commands, &relay}) f->close();
  // WHEN the chain is measured
  const ChainLatency chain = measure_chain_latency(dir.string());
  // THEN every command but the repeated one is a candidate, all but the lost one are traced, each
  // 1 + 0.5 + 2.5 (the command 4 ms after the pose) + 13 ms = 17 ms, across the restart too
  EXPECT_EQ(chain.commands, 20u);
  EXPECT_EQ(chain.changes, 19u);
  EXPECT_EQ(chain.unmatched, 1u);
  ASSERT_EQ(chain.samples.size(), 18u);
  for (const ChainSample& s : chain.samples) EXPECT_NEAR(s.latency(), 0.017, 1e-6) << s.t_true;
  EXPECT_NEAR(chain.median, 0.017, 1e-6);
  EXPECT_NEAR(chain.p99, 0.017, 1e-6);
  EXPECT_TRUE(fs::is_regular_file(dir / "chain_latency.csv"));
  fs::remove_all(dir);
}

TEST(ChainLatency, AFolderWithoutTheLabsTablesIsNamedInTheError) {
  const fs::path dir =
      fs::temp_directory_path() / ("wingswarm_chain_empty_" + std::to_string(getpid()));
  fs::create_directories(dir);
  try {
    measure_chain_latency(dir.string());
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("lab.yaml"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wingswarm::analysis
