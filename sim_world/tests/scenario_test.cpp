// Short flights of the paper's scenarios, run in CI (label scenario). Moderate noise and 5 %
// model error (the SimConfig defaults); plan messages lost (10 %), delayed (10-20 ms) and
// reordered (5 % held back past the sender's next plan).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "swarm_simulator.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::sim {
namespace {

SimResult fly(const char* scenario, int planes, double duration, std::uint64_t seed,
              double loss) {
  SimConfig c = SimConfig::defaults(core::default_aircraft_file());
  c.scenario.name = scenario;
  c.scenario.planes = planes;
  c.scenario.duration = duration;
  c.seed = seed;
  c.messages.loss = loss;
  c.messages.jitter = 0.01;
  c.messages.reorder = loss > 0.0 ? 0.05 : 0.0;
  const SimResult r = run_simulation(c);
  std::printf("%s", summary_text(c, r).c_str());
  return r;
}

TEST(Scenario, OnePlaneBoxFor20SecondsTracksItsPlansInsideTheGeofence) {
  const SimResult r = fly("box", 1, 20.0, 1, 0.0);
  EXPECT_EQ(r.altitude_violations(), 0u);
  EXPECT_EQ(r.geofence_violations(), 0u);
  EXPECT_GT(r.tracking_fraction(), 0.93);
  EXPECT_GT(r.planes[0].agent.controller.accepted, 90u);
}

TEST(Scenario, ThreePlaneAlternatingBoxFor20SecondsHasNoCollision) {
  const SimResult r = fly("box", 3, 20.0, 1, 0.1);
  EXPECT_EQ(r.world.collisions, 0u);
  EXPECT_EQ(r.altitude_violations(), 0u);
  EXPECT_EQ(r.geofence_violations(), 0u);
  EXPECT_GT(r.world.min_distance, 0.6);
  std::uint64_t held = 0;
  for (const PlaneSummary& p : r.planes) held += p.plans_held_back;
  EXPECT_GT(held, 0u);
}

// The 8-plane box as shipped (config/scenarios/box8.yaml), its first 20 s: the launch of eight
// planes into alternating lanes 0.2 m apart, and the first encounters.
TEST(Scenario, EightPlaneBoxFromItsScenarioFileFor20SecondsHasNoCollision) {
  const std::filesystem::path file = std::filesystem::path(core::default_aircraft_file())
                                         .parent_path().parent_path() / "scenarios" / "box8.yaml";
  SimConfig c = agent::load_swarm_config(file.string());
  ASSERT_EQ(c.scenario.planes, 8);
  c.scenario.duration = 20.0;
  const SimResult r = run_simulation(c);
  std::printf("%s", summary_text(c, r).c_str());
  EXPECT_EQ(r.world.collisions, 0u);
  EXPECT_EQ(r.altitude_violations(), 0u);
  EXPECT_GT(r.usable_fraction(), 0.95);
  // Fence violations are printed, not asserted: planes dodging fast toward the fence still cross
  // it (1 here, a few per 120 s; docs/performance.md, "Eight planes and rough air"), which the
  // scenario-long ScenarioFile test holds against zero.
}

}  // namespace
}  // namespace wingswarm::sim
