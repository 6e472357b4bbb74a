// `wingswarm paper` with tiny settings: it flies both maneuvers in parallel child processes,
// writes its table with both rows, two shards merged equal the unsharded study, and studies
// under two conditions (model error, gusts) are kept apart.

#include "paper_study.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "swarm_simulator.hpp"

namespace wingswarm::analysis {
namespace {
namespace fs = std::filesystem;

const fs::path kRoot = fs::temp_directory_path() / "wingswarm_paper_study_test";

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int tool(const std::string& args) {
  const std::string cmd = std::string(WINGSWARM_TOOL) + " paper --no-progress " + args + " > " +
                          (kRoot / "last.log").string() + " 2>&1";
  return std::system(cmd.c_str());
}

// A number as the study prints it (%.3g).
std::string format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The table part of paper.md (the time table depends on the machine).
std::string bound_tables(const std::string& md) { return md.substr(0, md.find("### Time")); }

class PaperStudy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kRoot);
    fs::create_directories(kRoot);
  }
  static void TearDownTestSuite() { fs::remove_all(kRoot); }
};

TEST_F(PaperStudy, TinyStudyWritesBothManeuversAndShardsMergeToTheSameTrials) {
  const std::string tiny = " --flights 2 --flight-duration 3 --jobs 2 ";
  ASSERT_EQ(tool(tiny + "--out " + (kRoot / "all").string()), 0) << slurp(kRoot / "last.log");
  const std::string md = slurp(kRoot / "all" / "paper.md");
  EXPECT_NE(md.find("| 1 plane box (box1) | 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 3 plane box (box3) | 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("0.0517 (1031 trials)"), std::string::npos);  // the paper's beside ours
  EXPECT_NE(md.find("0.0314 (2997 trials)"), std::string::npos);

  ASSERT_EQ(tool(tiny + "--shard 1/2 --out " + (kRoot / "s1").string()), 0);
  ASSERT_EQ(tool(tiny + "--shard 2/2 --out " + (kRoot / "s2").string()), 0);
  ASSERT_EQ(tool("--merge " + (kRoot / "s1").string() + " " + (kRoot / "s2").string() + " --out " +
                 (kRoot / "merged").string()),
            0)
      << slurp(kRoot / "last.log");

  const std::vector<FlightOutcome> whole = collect_outcomes({(kRoot / "all").string()});
  const std::vector<FlightOutcome> shards =
      collect_outcomes({(kRoot / "s1").string(), (kRoot / "s2").string()});
  ASSERT_EQ(whole.size(), 4u);
  ASSERT_EQ(shards.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(whole[i].flight.key, shards[i].flight.key);
    EXPECT_EQ(whole[i].flight.seed, shards[i].flight.seed);
    EXPECT_GT(whole[i].trials, 0u);
    EXPECT_EQ(whole[i].trials, shards[i].trials)
        << whole[i].flight.key << " seed " << whole[i].flight.seed;
    EXPECT_EQ(whole[i].violations, shards[i].violations);
  }
  EXPECT_EQ(bound_tables(slurp(kRoot / "merged" / "paper.md")), bound_tables(md));
}

// A study flies under one model error and one gust level: the flights take them, the table
// names them, and a study folder or a merge that would mix two conditions is refused.
TEST_F(PaperStudy, DisturbancesReachTheFlightsAndStudiesOfTwoConditionsAreKeptApart) {
  const std::string one = " --flights 1 --flight-duration 3 --maneuvers box1 ";
  const fs::path hard = kRoot / "hard";
  const fs::path plain = kRoot / "plain";
  ASSERT_EQ(tool(one + "--model-error 0.2 --gust 0.3 --out " + hard.string()), 0)
      << slurp(kRoot / "last.log");
  ASSERT_EQ(tool(one + "--out " + plain.string()), 0) << slurp(kRoot / "last.log");

  const std::vector<FlightOutcome> h = collect_outcomes({hard.string()});
  const std::vector<FlightOutcome> p = collect_outcomes({plain.string()});
  ASSERT_EQ(h.size(), 1u);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_DOUBLE_EQ(h[0].flight.model_error, 0.2);
  EXPECT_DOUBLE_EQ(h[0].flight.gust_sigma, 0.3);
  const agent::WorldSettings defaults;
  EXPECT_DOUBLE_EQ(p[0].flight.model_error, defaults.model_error);
  EXPECT_DOUBLE_EQ(p[0].flight.gust_sigma, defaults.gust_sigma);
  EXPECT_NE(slurp(fs::path(h[0].flight.dir) / "config.yaml").find("model_error: 0.2"),
            std::string::npos);
  // The same seed under another condition is another flight.
  EXPECT_NE(slurp(fs::path(h[0].flight.dir) / "truth.csv"),
            slurp(fs::path(p[0].flight.dir) / "truth.csv"));
  EXPECT_NE(slurp(hard / "paper.md").find("model error 0.2, gusts 0.3 m/s"), std::string::npos);

  // The same study again, at a value with more digits than a short print keeps: resumed, not
  // refused (trials.yaml keeps the condition exactly).
  const std::string odd = one + "--model-error 0.123456789012 --out " + (kRoot / "odd").string();
  ASSERT_EQ(tool(odd), 0) << slurp(kRoot / "last.log");
  ASSERT_EQ(tool(odd), 0) << slurp(kRoot / "last.log");
  EXPECT_NE(slurp(kRoot / "last.log").find("(1 already flown)"), std::string::npos)
      << slurp(kRoot / "last.log");

  // More flights of the default condition into the hard study's folder: refused, nothing flown.
  EXPECT_NE(tool(one + "--out " + hard.string()), 0);
  EXPECT_NE(slurp(kRoot / "last.log").find("holds flights under model error 0.2, gusts 0.3 m/s"),
            std::string::npos)
      << slurp(kRoot / "last.log");
  EXPECT_DOUBLE_EQ(collect_outcomes({hard.string()})[0].flight.model_error, 0.2);

  // Merging the two: refused, naming both.
  EXPECT_NE(tool("--merge " + hard.string() + " " + plain.string() + " --out " +
                 (kRoot / "mixed").string()),
            0);
  const std::string log = slurp(kRoot / "last.log");
  EXPECT_NE(log.find("different disturbances"), std::string::npos) << log;
  EXPECT_NE(log.find("model error 0.2, gusts 0.3 m/s"), std::string::npos) << log;
  EXPECT_NE(log.find("model error " + format(defaults.model_error) + ", gusts " +
                     format(defaults.gust_sigma) + " m/s"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(kRoot / "mixed" / "paper.md"));
}

TEST(PaperStudyPlan, ShardsPartitionTheFlightsAndDefaultsMatchThePaperTrials) {
  PaperStudyOptions o;
  o.out_dir = "x";
  o.flights = 3;
  const std::vector<FlightJob> all = plan_study(o);
  ASSERT_EQ(all.size(), 6u);
  o.shard_count = 2;
  o.shard_index = 1;
  const std::vector<FlightJob> a = plan_study(o);
  o.shard_index = 2;
  const std::vector<FlightJob> b = plan_study(o);
  EXPECT_EQ(a.size() + b.size(), all.size());
  EXPECT_EQ(a[0].dir, all[0].dir);
  EXPECT_EQ(b[0].dir, all[1].dir);
  o.shard_index = 3;
  EXPECT_THROW(plan_study(o), std::invalid_argument);

  // Defaults: about the paper's 1031 + 3799 and 2997 + 8117 trials with 30 s flights.
  for (const StudyScenario& s : study_scenarios()) {
    const int n = flights_for_paper(s, 30.0);
    const double trials = n * s.planes * (30.0 / 0.2 - 3.0);
    EXPECT_GE(trials, s.paper_trials);
    EXPECT_LT(trials, s.paper_trials + s.planes * 150.0);
  }
  PaperStudyOptions seeds;
  seeds.seed_from = 5;
  seeds.seed_to = 7;
  seeds.scenarios = {"box3"};
  const std::vector<FlightJob> s = plan_study(seeds);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.front().seed, 5u);
  EXPECT_EQ(s.front().planes, 3);
}

}  // namespace
}  // namespace wingswarm::analysis
