#include "network_sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "swarm_launcher.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;

struct Row {
  std::string traffic, scenario;
  double loss = 0.0;
  std::uint64_t seed = 0;
  int world_exit = 0;
  double collisions = 0, min_distance = 0, age_median = 0, age_max = 0, network_dropped = 0,
         measured_min = 0, measured_max = 0, plans_missed_max = 0, fallbacks = 0,
         deadline_misses = 0, failsafe_cycles = 0, planes_down = 0;
};

std::string percent_label(double loss) {
  char b[16];
  std::snprintf(b, sizeof b, "%02.0f", 100.0 * loss);
  return b;
}

Row read_row(const fs::path& dir, Row r) {
  const core::ConfigNode s = core::ConfigNode::load_file((dir / "summary.yaml").string());
  r.collisions = s.number_or("collisions", -1.0);
  r.min_distance = s.number_or("min_distance", -1.0);
  r.age_median = s.number_or("plan_age_median", -1.0);
  r.age_max = s.number_or("plan_age_max", -1.0);
  r.network_dropped = s.number_or(r.traffic == "state" ? "network_state_dropped"
                                                       : "network_plan_dropped", 0.0);
  r.measured_min = s.number_or("peer_plan_loss_min", 0.0);
  r.measured_max = s.number_or("peer_plan_loss_max", 0.0);
  r.plans_missed_max = s.number_or("peer_plans_missed_max", 0.0);
  r.fallbacks = s.number_or("fallbacks", 0.0);
  r.deadline_misses = s.number_or("deadline_misses", 0.0);
  r.failsafe_cycles = s.number_or("failsafe_cycles", 0.0);
  std::ifstream events(dir / "events.csv");
  for (std::string line; std::getline(events, line);) {
    // t,plane,other,event,value: event 10 is a plane on the floor
    std::stringstream f(line);
    std::string field;
    for (int i = 0; i < 4 && std::getline(f, field, ','); ++i) {
    }
    if (field == "10") ++r.planes_down;
  }
  const fs::path processes = dir / "processes.yaml";
  if (fs::is_regular_file(processes)) {
    r.world_exit = static_cast<int>(
        core::ConfigNode::load_file(processes.string())["world"].number_or("exit", 0.0));
  }
  return r;
}

}  // namespace

std::string run_network_sweep(const SweepOptions& o, const std::atomic<bool>& stop) {
  if (o.out_dir.empty()) throw std::invalid_argument("netsweep: --out is required");
  for (const std::string& t : o.traffic) {
    if (t != "plan" && t != "state" && t != "command") {
      throw std::invalid_argument("netsweep: traffic must be plan, state or command, not " + t);
    }
  }
  for (double l : o.losses) {
    if (!(l >= 0.0 && l <= 1.0)) throw std::invalid_argument("netsweep: losses must be in [0, 1]");
  }
  if (o.seed_from < 1 || o.seed_to < o.seed_from) throw std::invalid_argument("netsweep: bad seeds");
  fs::create_directories(o.out_dir);
  std::vector<Row> rows;
  const std::size_t total = o.traffic.size() * o.losses.size() * o.scenarios.size() *
                            static_cast<std::size_t>(o.seed_to - o.seed_from + 1);
  std::size_t done = 0;
  for (const std::string& traffic : o.traffic) {
    for (double loss : o.losses) {
      for (const std::string& scenario : o.scenarios) {
        for (std::uint64_t seed = o.seed_from; seed <= o.seed_to && !stop.load(); ++seed) {
          const fs::path dir = fs::path(o.out_dir) / (traffic + "-" + percent_label(loss) + "-" +
                                                      scenario + "-s" + std::to_string(seed));
          Row r;
          r.traffic = traffic;
          r.scenario = scenario;
          r.loss = loss;
          r.seed = seed;
          ++done;
          if (!fs::is_regular_file(dir / "summary.yaml")) {
            fs::remove_all(dir);  // an interrupted flight's folder: flown again
            FlyOptions f;
            f.out_dir = dir.string();
            f.hosts = "netns";
            f.domain = o.domain;
            f.progress = false;
            f.sets = {"scenario.name=" + scenario, "scenario.planes=" + std::to_string(o.planes),
                      "scenario.duration=" + std::to_string(o.duration),
                      "seed=" + std::to_string(seed),
                      "network.loss_" + traffic + "=" + std::to_string(loss)};
            f.sets.insert(f.sets.end(), o.sets.begin(), o.sets.end());
            if (o.progress) {
              std::printf("netsweep %zu/%zu: %s loss %s %%, %s, seed %llu\n", done, total,
                          traffic.c_str(), percent_label(loss).c_str(), scenario.c_str(),
                          static_cast<unsigned long long>(seed));
              std::fflush(stdout);
            }
            const FlySummary s = fly_distributed(f, stop);
            if (stop.load()) break;
            if (!fs::is_regular_file(dir / "summary.yaml")) {
              std::fprintf(stderr, "netsweep: %s left no summary (world exit %d)\n",
                           dir.string().c_str(), s.world_exit);
              continue;
            }
          }
          rows.push_back(read_row(dir, r));
        }
      }
    }
  }

  {
    std::ofstream csv(fs::path(o.out_dir) / "sweep.csv");
    csv << "traffic,loss,scenario,seed,world_exit,collisions,min_distance,plan_age_median,"
           "plan_age_max,network_dropped,agents_measured_min,agents_measured_max,"
           "plans_missed_max,fallbacks,deadline_misses,failsafe_cycles,planes_down\n";
    for (const Row& r : rows) {
      csv << r.traffic << ',' << r.loss << ',' << r.scenario << ',' << r.seed << ',' << r.world_exit
          << ',' << r.collisions << ',' << r.min_distance << ',' << r.age_median << ','
          << r.age_max << ',' << r.network_dropped << ',' << r.measured_min << ','
          << r.measured_max << ',' << r.plans_missed_max << ',' << r.fallbacks << ','
          << r.deadline_misses << ',' << r.failsafe_cycles << ',' << r.planes_down << '\n';
    }
  }
  // The grid summed over seeds.
  std::map<std::tuple<std::string, double, std::string>, std::vector<Row>> cells;
  for (const Row& r : rows) cells[{r.traffic, r.loss, r.scenario}].push_back(r);
  std::ostringstream md;
  md << "| traffic | injected loss | scenario | flights | collisions | min distance [m] | plan age "
        "median [ms] | plan age max [ms] | dropped by the network | loss the agents measured | "
        "plans with no copy, worst peer | fallbacks | deadline misses | failsafe cycles | planes "
        "down |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char line[512];
  for (const std::string& traffic : o.traffic) {
    for (double loss : o.losses) {
      for (const std::string& scenario : o.scenarios) {
        const auto it = cells.find({traffic, loss, scenario});
        if (it == cells.end()) continue;
        const std::vector<Row>& v = it->second;
        double collisions = 0, dmin = 1e9, age_max = 0, dropped = 0, mmin = 1, mmax = 0,
               missed = 0, fallbacks = 0, misses = 0, failsafe = 0, down = 0;
        std::vector<double> medians;
        for (const Row& r : v) {
          collisions += r.collisions;
          dmin = std::min(dmin, r.min_distance);
          age_max = std::max(age_max, r.age_max);
          dropped += r.network_dropped / static_cast<double>(v.size());
          mmin = std::min(mmin, r.measured_min);
          mmax = std::max(mmax, r.measured_max);
          missed = std::max(missed, r.plans_missed_max);
          fallbacks += r.fallbacks;
          misses += r.deadline_misses;
          failsafe += r.failsafe_cycles;
          down += r.planes_down;
          medians.push_back(r.age_median);
        }
        std::sort(medians.begin(), medians.end());
        std::snprintf(line, sizeof line,
                      "| %s | %.0f %% | %s | %zu | %.0f | %.3f | %.0f | %.0f | %.1f %% | %.1f-%.1f %% "
                      "| %.1f %% | %.0f | %.0f | %.0f | %.0f |\n",
                      traffic.c_str(), 100.0 * loss, scenario.c_str(), v.size(), collisions, dmin,
                      1e3 * medians[medians.size() / 2], 1e3 * age_max, 100.0 * dropped,
                      100.0 * mmin, 100.0 * mmax, 100.0 * missed, fallbacks, misses, failsafe,
                      down);
        md << line;
      }
    }
  }
  std::ofstream(fs::path(o.out_dir) / "sweep.md") << md.str();
  return md.str();
}

}  // namespace wingswarm::analysis
