// The issue's result targets: 120 s flights, seeds 1-5, moderate noise and 5 % model error
// (label scenario-long; not run by CI: about 3-6 minutes per 3-plane flight on one core today).
#include <gtest/gtest.h>

#include <cstdio>

#include "swarm_simulator.hpp"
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
  const SimResult r = run_simulation(cfg);
  std::printf("%s", summary_text(cfg, r).c_str());
  EXPECT_EQ(r.altitude_violations(), 0u);
  if (c.planes == 1) {
    EXPECT_EQ(r.geofence_violations(), 0u);
    EXPECT_GE(r.tracking_fraction(), 0.93);
  } else {
    EXPECT_EQ(r.collisions, 0u);
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, LongScenario,
                         ::testing::Combine(::testing::Values(Case{"box", 1}, Case{"box", 3},
                                                              Case{"search", 3}, Case{"box", 4}),
                                            ::testing::Range(1, 6)));

}  // namespace
}  // namespace wingswarm::sim
