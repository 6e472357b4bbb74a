#include "swarm_simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::sim {
namespace {

SimConfig short_config(int planes, double duration) {
  SimConfig c = SimConfig::defaults(core::default_aircraft_file());
  c.scenario.planes = planes;
  c.scenario.duration = duration;
  return c;
}

int count_lines(const std::string& path) {
  std::ifstream f(path);
  int n = 0;
  for (std::string line; std::getline(f, line);) ++n;
  return n;
}

TEST(SwarmSimulator, SameSeedGivesTheSameRunAndAnotherSeedADifferentOne) {
  SimConfig c = short_config(2, 1.5);
  c.messages.loss = 0.3;
  const SimResult a = run_simulation(c);
  const SimResult b = run_simulation(c);
  ASSERT_EQ(a.planes.size(), 2u);
  EXPECT_EQ(a.world.min_distance, b.world.min_distance);
  EXPECT_EQ(a.world.mean_closest_pair, b.world.mean_closest_pair);
  for (std::size_t i = 0; i < a.planes.size(); ++i) {
    EXPECT_EQ(a.planes[i].tracking_error_mean, b.planes[i].tracking_error_mean);
    EXPECT_EQ(a.planes[i].plans_lost, b.planes[i].plans_lost);
    EXPECT_EQ(a.planes[i].agent.controller.accepted, b.planes[i].agent.controller.accepted);
  }
  c.seed = 2;
  const SimResult d = run_simulation(c);
  EXPECT_NE(a.planes[0].tracking_error_mean, d.planes[0].tracking_error_mean);
}

TEST(SwarmSimulator, TotalMessageLossMeansNoPeerPlanArrives) {
  SimConfig c = short_config(2, 1.0);
  c.messages.loss = 1.0;
  const SimResult r = run_simulation(c);
  for (const PlaneSummary& p : r.planes) {
    EXPECT_EQ(p.agent.plans_received, 0u);
    EXPECT_GT(p.plans_lost, 0u);
  }
  c.messages.loss = 0.0;
  const SimResult ok = run_simulation(c);
  for (const PlaneSummary& p : ok.planes) {
    EXPECT_GT(p.agent.plans_received, 0u);
    EXPECT_EQ(p.plans_lost, 0u);
  }
}

TEST(SwarmSimulator, HeldBackPlansArriveAfterNewerOnesAndAreRejectedAsOutOfOrder) {
  // GIVEN every message held back past the sender's next plan, half of them (seeded)
  SimConfig c = short_config(2, 2.0);
  c.messages.reorder = 0.5;
  c.messages.jitter = 0.02;
  c.agent.republish_on_failure = false;  // repeats of a current plan are refused too
  const SimResult a = run_simulation(c);
  const SimResult b = run_simulation(c);
  for (std::size_t i = 0; i < a.planes.size(); ++i) {
    const PlaneSummary& p = a.planes[i];
    // THEN some arrive after a newer plan of the same sender and the obstacle map refuses them
    EXPECT_GT(p.plans_held_back, 0u);
    EXPECT_GT(p.agent.plans_rejected, 0u);
    EXPECT_LE(p.agent.plans_rejected, p.plans_held_back);
    // AND the draws are seeded: the same run twice is the same run
    EXPECT_EQ(p.plans_held_back, b.planes[i].plans_held_back);
    EXPECT_EQ(p.agent.plans_rejected, b.planes[i].agent.plans_rejected);
    EXPECT_EQ(p.tracking_error_mean, b.planes[i].tracking_error_mean);
  }
  c.messages.reorder = 0.0;
  for (const PlaneSummary& p : run_simulation(c).planes) {
    EXPECT_EQ(p.plans_held_back, 0u);
    EXPECT_EQ(p.agent.plans_rejected, 0u);  // jitter 0.02 s < T: no reordering
  }
}

TEST(SwarmSimulator, RunFolderHoldsConfigSummaryAndOneRowPerCyclePerPlane) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / "wingswarm_sim_run_folder_test").string();
  std::filesystem::remove_all(dir);
  SimConfig c = short_config(2, 1.0);
  c.out_dir = dir;
  const SimResult r = run_simulation(c);
  for (const char* f : {"config.yaml", "summary.yaml", "truth.csv", "estimates.csv",
                        "commands.csv", "plans.csv", "plan_knots.csv", "distances.csv",
                        "events.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  }
  // Control cycles at 50 Hz from t = 0.01 s... (first at the second mocap frame, t = 0.02).
  const int cycles = 50;  // t = 0.02 .. 1.00
  EXPECT_EQ(count_lines(dir + "/truth.csv"), 1 + 2 * cycles);
  EXPECT_EQ(count_lines(dir + "/commands.csv"), 1 + 2 * cycles);
  std::uint64_t solves = 0;
  for (const PlaneSummary& p : r.planes) solves += p.agent.solves;
  EXPECT_EQ(count_lines(dir + "/plans.csv"), 1 + static_cast<int>(solves));
  std::ifstream cfg(dir + "/config.yaml");
  std::string text;
  for (std::string line; std::getline(cfg, line);) text += line + '\n';
  EXPECT_NE(text.find("loss: 0"), std::string::npos);
  EXPECT_NE(text.find("tvlqr_q: [25, 25, 25, 50"), std::string::npos);
  EXPECT_NE(text.find("\nwarm_stall_iterations: 20"), std::string::npos);
  EXPECT_NE(text.find("\nattempts_side_by_side: true"), std::string::npos);
  // Every interval's iterations over all its attempts, never fewer than the last attempt's.
  std::ifstream plans(dir + "/plans.csv");
  std::string header;
  std::getline(plans, header);
  const auto column = [&header](const std::string& name) {
    int index = 0;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = header.find(',', start);
      if (header.substr(start, end - start) == name) return index;
      if (end == std::string::npos) return -1;
      start = end + 1;
      ++index;
    }
  };
  const int iterations = column("iterations"), all = column("iterations_all");
  ASSERT_GE(iterations, 0);
  ASSERT_GE(all, 0);
  ASSERT_GE(column("first_status"), 0);
  int rows = 0;
  for (std::string line; std::getline(plans, line); ++rows) {
    std::vector<double> v;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = line.find(',', start);
      v.push_back(std::stod(line.substr(start, end - start)));
      if (end == std::string::npos) break;
      start = end + 1;
    }
    ASSERT_GT(v.size(), static_cast<std::size_t>(all));
    EXPECT_GE(v[static_cast<std::size_t>(all)], v[static_cast<std::size_t>(iterations)]) << line;
  }
  EXPECT_GT(rows, 0);
  // Gaps of airframe boxes and parts, both measured or neither (-1), parts never the closer.
  std::ifstream distances(dir + "/distances.csv");
  std::getline(distances, header);
  EXPECT_EQ(header, "t,closest_pair_distance,plane_a,plane_b,min_box_distance,min_part_distance");
  for (std::string line; std::getline(distances, line);) {
    const std::size_t part_at = line.rfind(',');
    const std::size_t box_at = line.rfind(',', part_at - 1);
    const double box_gap = std::stod(line.substr(box_at + 1, part_at - box_at - 1));
    const double part_gap = std::stod(line.substr(part_at + 1));
    EXPECT_EQ(box_gap < 0.0, part_gap < 0.0) << line;
    if (box_gap >= 0.0) {
      EXPECT_GE(part_gap + 1e-9, box_gap) << line;
    }
  }
  std::ifstream summary(dir + "/summary.yaml");
  text.clear();
  for (std::string line; std::getline(summary, line);) text += line + '\n';
  EXPECT_NE(text.find("\nhull_contacts: "), std::string::npos);
  EXPECT_NE(text.find("\nmin_part_distance: "), std::string::npos);
  EXPECT_NE(text.find("\ncpu_time: "), std::string::npos);
  EXPECT_GT(r.cpu_time, 0.0);
  std::filesystem::remove_all(dir);
}

// A run folder's CSV file as lines, without the given columns (by header name).
std::vector<std::string> csv_without(const std::string& path, const std::vector<std::string>& drop) {
  std::ifstream f(path);
  std::vector<std::string> lines;
  std::vector<bool> keep;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = line.find(',', start);
      fields.push_back(line.substr(start, end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
    if (keep.empty()) {
      for (const std::string& name : fields) {
        keep.push_back(std::find(drop.begin(), drop.end(), name) == drop.end());
      }
    }
    std::string kept;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (i >= keep.size() || keep[i]) kept += fields[i] + ',';
    }
    lines.push_back(kept);
  }
  return lines;
}

// The events of a run folder but overruns of T (event 7), which are measured in wall time.
std::vector<std::string> events_but_overruns(const std::string& dir) {
  std::vector<std::string> kept;
  for (const std::string& line : csv_without(dir + "/events.csv", {})) {
    // t,plane,other,event,value
    std::size_t at = 0;
    for (int comma = 0; comma < 3; ++comma) at = line.find(',', at) + 1;
    if (line.compare(at, 2, "7,") != 0) kept.push_back(line);
  }
  return kept;
}

// Two runs flew the same flight: the same counts, and run folders that agree bit for bit but for
// the wall-clock columns and overrun events.
void expect_same_flight(const SimResult& a, const std::string& dir_a, const SimResult& b,
                        const std::string& dir_b) {
  ASSERT_EQ(a.planes.size(), b.planes.size());
  for (std::size_t i = 0; i < a.planes.size(); ++i) {
    const PlaneSummary& pa = a.planes[i];
    const PlaneSummary& pb = b.planes[i];
    EXPECT_EQ(pa.agent.solves, pb.agent.solves);
    EXPECT_EQ(pa.agent.cold_retries, pb.agent.cold_retries);
    EXPECT_EQ(pa.agent.separation_retries, pb.agent.separation_retries);
    EXPECT_EQ(pa.agent.separation_rescues, pb.agent.separation_rescues);
    EXPECT_EQ(pa.iterations_mean, pb.iterations_mean);
    EXPECT_EQ(pa.tracking_error_mean, pb.tracking_error_mean);
    EXPECT_EQ(pa.plans_lost, pb.plans_lost);
    EXPECT_EQ(pa.agent.republished, pb.agent.republished);
  }
  EXPECT_EQ(a.world.min_distance, b.world.min_distance);
  for (const char* f : {"truth.csv", "estimates.csv", "commands.csv", "plan_knots.csv",
                        "distances.csv"}) {
    EXPECT_EQ(csv_without(dir_a + "/" + f, {}), csv_without(dir_b + "/" + f, {})) << f;
  }
  const std::vector<std::string> clocks = {"solve_wall_time", "solver_time", "overrun"};
  const std::vector<std::string> plans = csv_without(dir_a + "/plans.csv", clocks);
  EXPECT_EQ(plans, csv_without(dir_b + "/plans.csv", clocks));
  EXPECT_GT(plans.size(), 20u);
  EXPECT_EQ(events_but_overruns(dir_a), events_but_overruns(dir_b));
}

// Seed 1's 3-plane box over 4 s (loss 0.1): warm attempts fail in it, and the retry at the
// smaller separation gives the plan.
SimConfig four_seconds_of_box3(const std::string& dir) {
  SimConfig c = short_config(3, 4.0);
  c.messages.loss = 0.1;
  c.out_dir = dir;
  std::filesystem::remove_all(c.out_dir);
  return c;
}

// The retry at retry_separation run beside the warm attempt, on a thread of the solve, and one
// after the other: the same flight (each attempt depends only on its problem).
TEST(SwarmSimulator, AttemptsBesideEachOtherFlyTheSameRunAsOneAfterTheOther) {
  const std::string base =
      (std::filesystem::temp_directory_path() / "wingswarm_sim_attempts").string();
  SimConfig c = four_seconds_of_box3(base + "_after");
  c.agent.attempts_side_by_side = false;
  const SimResult after = run_simulation(c);
  c = four_seconds_of_box3(base + "_beside");
  ASSERT_TRUE(c.agent.attempts_side_by_side);
  const SimResult beside = run_simulation(c);
  expect_same_flight(after, base + "_after", beside, base + "_beside");
  std::uint64_t separation_retries = 0, rescues = 0;
  for (const PlaneSummary& p : after.planes) {
    separation_retries += p.agent.separation_retries;
    rescues += p.agent.separation_rescues;
  }
  EXPECT_GT(separation_retries, 0u) << "no warm attempt failed: the test saw one path only";
  EXPECT_GT(rescues, 0u);
  std::filesystem::remove_all(base + "_after");
  std::filesystem::remove_all(base + "_beside");
}

TEST(SwarmSimulator, ModelErrorNeverMakesAnUnphysicalTruthAirframe) {
  // Seed 2 at 5 % once broke the inertia triangle inequality (J_zz > J_xx + J_yy) and threw.
  SimConfig c = short_config(3, 0.04);
  c.world.model_error = 0.2;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    c.seed = seed;
    EXPECT_NO_THROW(run_simulation(c)) << "seed " << seed;
  }
}

TEST(SwarmSimulator, InvalidConfigurationIsRejectedWithTheFieldNamed) {
  SimConfig c = short_config(1, 1.0);
  c.scenario.name = "loop";
  EXPECT_THROW(run_simulation(c), std::invalid_argument);
  c = short_config(1, 1.0);
  c.messages.delay = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = short_config(1, 1.0);
  c.messages.reorder = 1.5;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = short_config(1, 1.0);
  c.world.physics_step = 0.003;  // control period not a whole number of steps
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = short_config(1, 1.0);
  c.agent.stall_fraction = 0.0;
  try {
    c.validate();
    ADD_FAILURE() << "a zero stall fraction passed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stall_fraction"), std::string::npos) << e.what();
  }
  c = short_config(1, 1.0);
  c.agent.warm_stall_iterations = -1;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::sim
