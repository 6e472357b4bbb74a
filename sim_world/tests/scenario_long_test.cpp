// The issue's result targets: 120 s flights, seeds 1-5, moderate noise and 5 % model error,
// plan messages lost (10 %), delayed (10-20 ms) and reordered (5 %) (label scenario-long; not
// run by CI: half a minute to two minutes per multi-plane flight on the development machine on
// 17 Dec, two at a time).
// The real-time target (a 3-plane box at least 3x faster than real time) is a performance
// figure, not a test: it depends on the machine and its load, so the flight prints its ratio
// (summary_text) and docs/controller.md records it with the load.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "swarm_simulator.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::sim {
namespace {

struct Case {
  const char* scenario;
  int planes;
};

class LongScenario : public ::testing::TestWithParam<std::tuple<Case, int>> {};

TEST_P(LongScenario, MeetsTheIssueTargets) {
  const auto [c, seed] = GetParam();
  SimConfig cfg = SimConfig::defaults(core::default_aircraft_file());
  cfg.scenario.name = c.scenario;
  cfg.scenario.planes = c.planes;
  cfg.scenario.duration = 120.0;
  cfg.seed = static_cast<std::uint64_t>(seed);
  cfg.messages.loss = 0.1;
  cfg.messages.jitter = 0.01;
  cfg.messages.reorder = 0.05;
  const SimResult r = run_simulation(cfg);
  std::printf("%s", summary_text(cfg, r).c_str());
  EXPECT_EQ(r.altitude_violations(), 0u);
  if (c.planes == 1) {
    EXPECT_EQ(r.geofence_violations(), 0u);
    EXPECT_GE(r.tracking_fraction(), 0.93);
  } else {
    EXPECT_EQ(r.world.collisions, 0u);
    double paper_min = 0.0, paper_mean = 0.0;
    if (c.planes == 3 && std::string(c.scenario) == "box") {
      // As dense as before tubes were measured (2.4-2.5 m): safety is not bought by spreading out.
      EXPECT_GT(r.world.mean_closest_pair, 2.2);
      EXPECT_LT(r.world.mean_closest_pair, 2.75);
    }
    if (paper_distances(c.scenario, c.planes, &paper_min, &paper_mean)) {
      std::printf("  %s %d planes seed %d: min distance %.3f m (paper %.3f), average closest "
                  "pair %.3f m (paper %.2f)\n",
                  c.scenario, c.planes, seed, r.world.min_distance, paper_min, r.world.mean_closest_pair,
                  paper_mean);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, LongScenario,
                         ::testing::Combine(::testing::Values(Case{"box", 1}, Case{"box", 3},
                                                              Case{"search", 3}, Case{"box", 4}),
                                            ::testing::Range(1, 6)));

// The shipped scenario files of larger swarms and rough air (config/scenarios), 120 s, seeds 1-5.
struct FileCase {
  const char* file;
  bool rough;  // model error, gusts and noise: no geofence or usable-plan target, tubes reported
};

class ScenarioFile : public ::testing::TestWithParam<std::tuple<FileCase, int>> {};

TEST_P(ScenarioFile, FliesWithoutCollision) {
  const auto [c, seed] = GetParam();
  const std::filesystem::path file =
      std::filesystem::path(core::default_aircraft_file()).parent_path().parent_path() /
      "scenarios" / c.file;
  SimConfig cfg = agent::load_swarm_config(file.string());
  cfg.seed = static_cast<std::uint64_t>(seed);
  const SimResult r = run_simulation(cfg);
  std::printf("%s", summary_text(cfg, r).c_str());
  EXPECT_EQ(r.world.collisions, 0u);
  EXPECT_EQ(r.altitude_violations(), 0u);
  if (!c.rough) {
    EXPECT_EQ(r.geofence_violations(), 0u);
    EXPECT_GE(r.usable_fraction(), 0.98);
  }
}

INSTANTIATE_TEST_SUITE_P(Swarms, ScenarioFile,
                         ::testing::Combine(::testing::Values(FileCase{"box8.yaml", false},
                                                              FileCase{"search8.yaml", false},
                                                              FileCase{"box3-rough.yaml", true},
                                                              FileCase{"box4-rough.yaml", true}),
                                            ::testing::Range(1, 6)));

}  // namespace
}  // namespace wingswarm::sim
