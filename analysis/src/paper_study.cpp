#include "paper_study.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "child_process.hpp"
#include "json_writer.hpp"
#include "paper_reference.hpp"
#include "report_writer.hpp"
#include "run_analysis.hpp"
#include "swarm_simulator.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/hoeffding.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::analysis {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(s) / 3600,
                  (static_cast<int>(s) % 3600) / 60);
  }
  return buf;
}

// %.3g, or %.<decimals>f with decimals >= 0; "-" for a non-finite value.
std::string format_number(double v, int decimals = -1) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  if (decimals < 0) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  return buf;
}

std::string flight_name(const std::string& key, double duration, std::uint64_t seed) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s-%gs-seed%04llu", key.c_str(), duration,
                static_cast<unsigned long long>(seed));
  return buf;
}

// The shortest text that reads back as exactly v (for trials.yaml, a child's command line and
// messages that must tell two conditions apart).
std::string exact_number(double v) {
  char buf[32];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

bool same_disturbance(const FlightJob& a, const FlightJob& b) {
  return a.model_error == b.model_error && a.gust_sigma == b.gust_sigma;
}

std::string disturbance_text(const FlightJob& j) {
  return "model error " + exact_number(j.model_error) + ", gusts " + exact_number(j.gust_sigma) +
         " m/s";
}

bool read_outcome(const fs::path& file, FlightOutcome* out) {
  try {
    const core::ConfigNode n = core::ConfigNode::load_file(file.string());
    out->flight.key = n.string("key");
    out->flight.scenario = n.string("scenario");
    out->flight.planes = n.integer_in_or("planes", 1, 1000, 1);
    out->flight.seed = static_cast<std::uint64_t>(n.number("seed"));
    out->flight.duration = n.number("duration");
    out->trials = static_cast<std::uint64_t>(n.number("trials"));
    out->violations = static_cast<std::uint64_t>(n.number("violations"));
    out->wall_time = n.number_or("wall_time", 0.0);
    out->cpu_time = n.number_or("cpu_time", 0.0);
    // Files written before the study took these were flown with the simulator's defaults.
    const agent::WorldSettings world;
    out->flight.model_error = n.number_or("model_error", world.model_error);
    out->flight.gust_sigma = n.number_or("gust_sigma", world.gust_sigma);
    out->flight.dir = file.parent_path().string();
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

struct ScenarioStudy {
  const StudyScenario* scenario = nullptr;
  std::vector<const FlightOutcome*> flights;
  std::vector<core::FlightTrials> trials;
  std::uint64_t total_trials = 0, total_violations = 0;
  double mean_wall = 0.0, mean_cpu = 0.0, duration = 0.0;
  bool has_all = false, has_split = false;
  core::HoeffdingBound all;
  core::CrossValidationFold split;
  std::vector<core::CrossValidationFold> folds;
};

std::vector<ScenarioStudy> study(const std::vector<FlightOutcome>& outcomes,
                                 const PaperStudyOptions& options) {
  std::vector<ScenarioStudy> out;
  for (const StudyScenario& s : study_scenarios()) {
    ScenarioStudy st;
    st.scenario = &s;
    for (const FlightOutcome& o : outcomes) {
      if (o.flight.key != s.key) continue;
      st.flights.push_back(&o);
      st.trials.push_back({fs::path(o.flight.dir).filename().string(), o.trials, o.violations});
      st.total_trials += o.trials;
      st.total_violations += o.violations;
      st.mean_wall += o.wall_time;
      st.mean_cpu += o.cpu_time > 0.0 ? o.cpu_time : o.wall_time;  // older trials.yaml: no CPU
      st.duration = o.flight.duration;
    }
    if (st.flights.empty()) continue;
    st.mean_wall /= static_cast<double>(st.flights.size());
    st.mean_cpu /= static_cast<double>(st.flights.size());
    if (st.total_trials > 0) {
      st.has_all = true;
      st.all = core::HoeffdingBound::from(st.trials, options.delta);
    }
    if (st.flights.size() >= 2) {
      try {
        st.split =
            core::split_validate(st.trials, s.bound_fraction, options.split_seed, options.delta);
        st.has_split = true;
      } catch (const std::invalid_argument&) {
        st.has_split = false;
      }
      try {
        st.folds = core::cross_validate(st.trials, 1,
                                        std::min<int>(30, static_cast<int>(st.trials.size())),
                                        options.split_seed, options.delta);
      } catch (const std::invalid_argument&) {
        st.folds.clear();
      }
    }
    out.push_back(std::move(st));
  }
  return out;
}

void write_trials_yaml(const FlightOutcome& o, const std::string& dir) {
  const std::string tmp = dir + "/trials.yaml.tmp";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error(tmp + ": cannot be written");
    f.precision(10);
    f << "# Trials of the paper study's bound: plans with a complete tube window [t0, t0 + 2T],\n"
         "# violations = plans whose flown path left the tube (docs/analysis.md).\n";
    f << "key: " << o.flight.key << "\nscenario: " << o.flight.scenario
      << "\nplanes: " << o.flight.planes << "\nseed: " << o.flight.seed
      << "\nduration: " << o.flight.duration << "\ntrials: " << o.trials
      << "\nviolations: " << o.violations << "\nmodel_error: " << exact_number(o.flight.model_error)
      << "\ngust_sigma: " << exact_number(o.flight.gust_sigma) << "\nwall_time: " << o.wall_time
      << "\ncpu_time: " << o.cpu_time << "\n";
  }
  fs::rename(tmp, dir + "/trials.yaml");  // complete flights only: the marker for a resume
}

}  // namespace

const std::vector<StudyScenario>& study_scenarios() {
  static const std::vector<StudyScenario> kScenarios = {
      {"box1", "box", 1, 1031 + 3799, 1031.0 / (1031.0 + 3799.0)},
      {"box3", "box", 3, 2997 + 8117, 2997.0 / (2997.0 + 8117.0)},
  };
  return kScenarios;
}

int flights_for_paper(const StudyScenario& s, double flight_duration, double interval) {
  // Plans start about one interval after the launch; the last 2T of a flight are incomplete.
  const double per_plane = std::max(1.0, std::floor(flight_duration / interval) - 3.0);
  return static_cast<int>(std::ceil(s.paper_trials / (per_plane * s.planes)));
}

std::vector<FlightJob> plan_study(const PaperStudyOptions& options) {
  if (options.shard_count < 1 || options.shard_index < 1 ||
      options.shard_index > options.shard_count) {
    throw std::invalid_argument("--shard k/n needs 1 <= k <= n");
  }
  const agent::WorldSettings world;
  if (options.model_error && !(*options.model_error >= 0.0 && *options.model_error <= 0.49)) {
    throw std::invalid_argument("--model-error must be in [0, 0.49]");
  }
  if (options.gust_sigma && !(*options.gust_sigma >= 0.0 && *options.gust_sigma <= 5.0)) {
    throw std::invalid_argument("--gust must be in [0, 5] m/s");
  }
  std::vector<FlightJob> all;
  for (const StudyScenario& s : study_scenarios()) {
    if (!options.scenarios.empty() && std::find(options.scenarios.begin(), options.scenarios.end(),
                                                s.key) == options.scenarios.end()) {
      continue;
    }
    std::uint64_t from = 1;
    std::uint64_t to =
        options.flights > 0
            ? static_cast<std::uint64_t>(options.flights)
            : static_cast<std::uint64_t>(flights_for_paper(s, options.flight_duration));
    if (options.seed_from > 0) {
      from = options.seed_from;
      to = options.seed_to;
    }
    for (std::uint64_t seed = from; seed <= to; ++seed) {
      const std::string name = flight_name(s.key, options.flight_duration, seed);
      FlightJob j{s.key, s.scenario, s.planes, seed, options.flight_duration,
                  (fs::path(options.out_dir) / "flights" / name).string()};
      j.model_error = options.model_error.value_or(world.model_error);
      j.gust_sigma = options.gust_sigma.value_or(world.gust_sigma);
      all.push_back(j);
    }
  }
  std::vector<FlightJob> mine;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(options.shard_count)) ==
        options.shard_index - 1) {
      mine.push_back(all[i]);
    }
  }
  return mine;
}

FlightOutcome fly_study_flight(const FlightJob& job, const std::string& aircraft) {
  const auto t0 = Clock::now();
  const std::clock_t c0 = std::clock();
  const std::string file = aircraft.empty() ? core::default_aircraft_file() : aircraft;
  sim::SimConfig config = sim::SimConfig::defaults(file);
  config.seed = job.seed;
  config.scenario.name = job.scenario;
  config.scenario.planes = job.planes;
  config.scenario.duration = job.duration;
  config.world.model_error = job.model_error;
  config.world.gust_sigma = job.gust_sigma;
  config.out_dir = job.dir;
  fs::create_directories(job.dir);
  sim::run_simulation(config);

  ReadOptions read;
  read.aircraft_override = file;
  const RunAnalysis a = analyse_run(read_run_folder(job.dir, read), AnalysisSettings{});
  FlightOutcome o;
  o.flight = job;
  o.trials = a.trials.trials;
  o.violations = a.trials.violations;
  o.wall_time = seconds_since(t0);
  o.cpu_time = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  write_trials_yaml(o, job.dir);
  return o;
}

std::vector<FlightOutcome> collect_outcomes(const std::vector<std::string>& study_dirs) {
  std::vector<FlightOutcome> out;
  std::set<std::string> seen;
  std::optional<FlightOutcome> first;  // every other flight's condition must be its
  for (const std::string& d : study_dirs) {
    if (!fs::is_directory(d)) throw std::runtime_error("study folder " + d + ": not a folder");
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::recursive_directory_iterator(d)) {
      if (e.is_regular_file() && e.path().filename() == "trials.yaml") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      FlightOutcome o;
      if (!read_outcome(f, &o)) {
        std::fprintf(stderr, "wingswarm paper: skipping unreadable %s\n", f.string().c_str());
        continue;
      }
      if (!first) {
        first = o;
      } else if (!same_disturbance(o.flight, first->flight)) {
        throw std::runtime_error(
            "study flights under different disturbances: " + first->flight.dir + " (" +
            disturbance_text(first->flight) + ") and " + o.flight.dir + " (" +
            disturbance_text(o.flight) + "); a bound is of one condition, study them apart");
      }
      if (seen.insert(flight_name(o.flight.key, o.flight.duration, o.flight.seed)).second)
        out.push_back(o);
    }
  }
  std::sort(out.begin(), out.end(), [](const FlightOutcome& a, const FlightOutcome& b) {
    return a.flight.key != b.flight.key ? a.flight.key < b.flight.key
                                        : a.flight.seed < b.flight.seed;
  });
  return out;
}

std::string study_table(const std::vector<FlightOutcome>& outcomes,
                        const PaperStudyOptions& options) {
  const std::vector<ScenarioStudy> studies = study(outcomes, options);
  std::ostringstream md;
  md << "## Paper study: Hoeffding bound of leaving the tube (the paper's simulation table)\n\n"
     << "Trial: one plan with a complete tube window [t0, t0 + 2T]; X = 1 if the flown path left "
        "the tube (rho over the first T, rho + epsilon over the second). Bound from a random "
        "part of the flights (the paper's share of trials), sample mean of the rest; "
     << "confidence " << format_number(1.0 - options.delta, 2) << ".";
  if (!outcomes.empty()) {
    md << " Flown with " << disturbance_text(outcomes.front().flight)
       << " (the truth model's parameters scaled by 1 + U(-e, e); wind per axis).";
  }
  md << "\n\n";
  md << "| Maneuver | Flights | Bound (trials) | Sample mean (trials) | Holds | "
        "Paper bound | Paper sample mean |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const ScenarioStudy& st : studies) {
    const paper::BoundNumbers* p = paper::bound(st.scenario->key);
    md << "| " << st.scenario->planes << " plane box (" << st.scenario->key << ") | "
       << st.flights.size() << " | ";
    if (st.has_split) {
      md << format_number(st.split.bound.bound) << " (" << st.split.bound.trials << " trials, "
         << st.split.bound.violations << " left) | " << format_number(st.split.held_out_mean)
         << " (" << st.split.held_out_trials << " trials, " << st.split.held_out_violations
         << " left) | " << (st.split.holds ? "yes" : "no") << " | ";
    } else if (st.has_all) {
      md << format_number(st.all.bound) << " (" << st.all.trials << " trials, " << st.all.violations
         << " left) | - (needs 2+ flights) | - | ";
    } else {
      md << "- (no trials) | - | - | ";
    }
    if (p != nullptr) {
      md << format_number(p->bound) << " (" << p->bound_trials << " trials) | "
         << format_number(p->sample_mean) << " (" << p->check_trials << " trials) |\n";
    } else {
      md << "- | - |\n";
    }
  }
  md << "\n### All trials and cross-validation\n\n"
     << "| Maneuver | Flights | Trials | Left the tube | Sample mean | Bound from all | "
        "Folds holding (one flight held out) |\n|---|---|---|---|---|---|---|\n";
  for (const ScenarioStudy& st : studies) {
    std::uint64_t holding = 0;
    for (const core::CrossValidationFold& f : st.folds) holding += f.holds ? 1 : 0;
    md << "| " << st.scenario->key << " | " << st.flights.size() << " | " << st.total_trials
       << " | " << st.total_violations << " | "
       << (st.has_all ? format_number(st.all.sample_mean) : "-") << " | "
       << (st.has_all ? format_number(st.all.bound) : "-") << " | ";
    if (st.folds.empty()) {
      md << "- |\n";
    } else {
      md << holding << " / " << st.folds.size() << " |\n";
    }
  }
  // The full study at the default size, from the CPU time per virtual second measured here.
  const int jobs = std::max(1, options.jobs);
  md << "\n### Time\n\n| Maneuver | Flight [s] | Wall per flight [s] | CPU per flight [s] | "
        "CPU per virtual second | Full study: flights of "
     << format_number(kDefaultFlightDuration, 0) << " s | CPU | with " << jobs
     << " jobs on idle cores |\n|---|---|---|---|---|---|---|---|\n";
  double total = 0.0;
  for (const ScenarioStudy& st : studies) {
    const int n = flights_for_paper(*st.scenario, kDefaultFlightDuration);
    const double per_second = st.duration > 0.0 ? st.mean_cpu / st.duration : 0.0;
    const double t = n * kDefaultFlightDuration * per_second;
    total += t;
    md << "| " << st.scenario->key << " | " << format_number(st.duration, 0) << " | "
       << format_number(st.mean_wall, 1) << " | " << format_number(st.mean_cpu, 1) << " | "
       << format_number(per_second, 2) << " | " << n << " | " << format_duration(t) << " | "
       << format_duration(t / jobs) << " |\n";
  }
  md << "\nEstimated full study (both maneuvers, the paper's trial counts): "
     << format_duration(total) << " of CPU, about " << format_duration(total / jobs) << " with "
     << jobs << " jobs on as many idle cores (wall time grows when the machine is shared). "
     << "Short flights overstate the cost per second: the first solves after the launch are "
        "the slowest.\n";
  return md.str();
}

namespace {

void write_study_files(const std::vector<FlightOutcome>& outcomes,
                       const PaperStudyOptions& options) {
  fs::create_directories(options.out_dir);
  const std::string table = study_table(outcomes, options);
  {
    std::ofstream f(fs::path(options.out_dir) / "paper.md");
    f << "# wingswarm paper study\n\n" << table;
  }
  const std::vector<ScenarioStudy> studies = study(outcomes, options);
  JsonWriter j;
  j.begin_object().value("delta", options.delta).begin_array("scenarios");
  for (const ScenarioStudy& st : studies) {
    j.begin_object()
        .value("key", st.scenario->key)
        .value("flights", static_cast<std::uint64_t>(st.flights.size()))
        .value("trials", st.total_trials)
        .value("violations", st.total_violations)
        .value("mean_wall_time", st.mean_wall)
        .value("has_split", st.has_split);
    if (st.has_split) {
      j.value("bound", st.split.bound.bound)
          .value("bound_trials", st.split.bound.trials)
          .value("held_out_mean", st.split.held_out_mean)
          .value("held_out_trials", st.split.held_out_trials)
          .value("holds", st.split.holds);
    }
    j.begin_array("flight_trials");
    for (const core::FlightTrials& t : st.trials) {
      j.begin_object()
          .value("name", t.name)
          .value("trials", t.trials)
          .value("violations", t.violations)
          .end_object();
    }
    j.end_array().end_object();
  }
  j.end_array().end_object();
  std::ofstream f(fs::path(options.out_dir) / "paper.json");
  f << j.str() << '\n';
  std::printf("%s", table.c_str());
  std::printf("\npaper study table: %s\n",
              (fs::path(options.out_dir) / "paper.md").string().c_str());
}

class ProgressBar {
 public:
  ProgressBar(std::size_t total, int jobs, bool enabled)
      : total_(total),
        jobs_(std::max(1, jobs)),
        enabled_(enabled),
        tty_(isatty(2) != 0),
        start_(Clock::now()) {}

  void done(const FlightJob& job, double seconds, bool ok,
            const std::map<std::string, std::size_t>& left_per_key) {
    ++done_;
    sum_[job.key] += seconds;
    ++count_[job.key];
    if (!enabled_) return;
    // Time left: each scenario's remaining flights at its measured mean (unmeasured ones at the
    // others' mean per plane), spread over the jobs.
    double per_plane = 0.0, planes = 0.0;
    for (const auto& [key, sum] : sum_) {
      per_plane += sum;
      planes += static_cast<double>(count_.at(key)) * planes_of(key);
    }
    per_plane /= std::max(1.0, planes);
    double left = 0.0;
    for (const auto& [key, n] : left_per_key) {
      const double mean =
          count_.count(key) ? sum_.at(key) / count_.at(key) : per_plane * planes_of(key);
      left += static_cast<double>(n) * mean;
    }
    left /= jobs_;
    const int width = 30;
    const int filled = static_cast<int>(width * done_ / std::max<std::size_t>(1, total_));
    std::fprintf(
        stderr, "%s[%s%s] %zu/%zu flights, elapsed %s, about %s left (%s seed %llu %s in %.0f s)%s",
        tty_ ? "\r" : "", std::string(static_cast<std::size_t>(filled), '#').c_str(),
        std::string(static_cast<std::size_t>(width - filled), '.').c_str(), done_, total_,
        format_duration(seconds_since(start_)).c_str(), format_duration(left).c_str(),
        job.key.c_str(), static_cast<unsigned long long>(job.seed), ok ? "done" : "FAILED", seconds,
        tty_ ? "   " : "\n");
    if (tty_ && done_ == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  static double planes_of(const std::string& key) {
    for (const StudyScenario& s : study_scenarios()) {
      if (s.key == key) return s.planes;
    }
    return 1.0;
  }
  std::size_t total_;
  std::size_t done_ = 0;
  int jobs_;
  bool enabled_, tty_;
  Clock::time_point start_;
  std::map<std::string, double> sum_;
  std::map<std::string, std::size_t> count_;
};

// The flights in turns of the maneuvers (box1 seed 1, box3 seed 1, box1 seed 2, ...), so that
// the time estimate has measured every maneuver early.
std::vector<FlightJob> interleave_maneuvers(const std::vector<FlightJob>& jobs) {
  std::map<std::string, std::vector<FlightJob>> by_key;
  for (const FlightJob& j : jobs) by_key[j.key].push_back(j);
  std::vector<FlightJob> out;
  for (std::size_t i = 0; out.size() < jobs.size(); ++i) {
    for (const auto& [key, list] : by_key) {
      if (i < list.size()) out.push_back(list[i]);
    }
  }
  return out;
}

// The full report over every flight of the study folder (--report).
void write_flights_report(const PaperStudyOptions& options) {
  ReportOptions ro;
  ro.out_dir = (fs::path(options.out_dir) / "report").string();
  ro.title = "wingswarm paper study";
  const ReportResult r =
      write_report(expand_run_dirs({(fs::path(options.out_dir) / "flights").string()}), ro);
  std::printf("report: %s\n", r.html.c_str());
}

}  // namespace

int run_paper_study(const PaperStudyOptions& options) {
  if (!options.merge.empty()) {
    const std::vector<FlightOutcome> outcomes = collect_outcomes(options.merge);
    if (outcomes.empty()) throw std::runtime_error("paper --merge: no flight with trials.yaml");
    write_study_files(outcomes, options);
    if (options.report) {
      ReportOptions ro;
      ro.out_dir = (fs::path(options.out_dir) / "report").string();
      ro.title = "wingswarm paper study";
      const ReportResult r = write_report(expand_run_dirs(options.merge), ro);
      std::printf("report: %s\n", r.html.c_str());
    }
    return 0;
  }
  if (options.finish) {
    const std::vector<FlightJob> missing = missing_flights(options);
    if (!missing.empty()) {
      std::string names;
      for (std::size_t i = 0; i < missing.size() && i < 10; ++i) {
        names += (i ? ", " : "") + fs::path(missing[i].dir).filename().string();
      }
      throw std::runtime_error("study folder " + options.out_dir + " lacks " +
                               std::to_string(missing.size()) + " of its flights (" + names +
                               (missing.size() > 10 ? ", ..." : "") +
                               "): fly them (resubmit the study), then merge");
    }
    const std::vector<FlightOutcome> outcomes = collect_outcomes({options.out_dir});
    write_study_files(outcomes, options);
    std::printf("wingswarm paper: %zu flights merged into %s/paper.md\n", outcomes.size(),
                options.out_dir.c_str());
    if (options.report) write_flights_report(options);
    return 0;
  }
  const std::vector<FlightJob> planned = plan_study(options);
  // A study folder holds flights of one condition: refuse to add others before flying any.
  if (!planned.empty() && fs::is_directory(options.out_dir)) {
    const std::vector<FlightOutcome> held = collect_outcomes({options.out_dir});
    if (!held.empty() && !same_disturbance(held.front().flight, planned.front())) {
      throw std::runtime_error("study folder " + options.out_dir + " holds flights under " +
                               disturbance_text(held.front().flight) + "; this study asks for " +
                               disturbance_text(planned.front()) + ": fly it into another --out");
    }
  }
  std::vector<FlightJob> jobs;
  std::size_t reused = 0;
  for (const FlightJob& j : planned) {
    FlightOutcome o;
    if (read_outcome(fs::path(j.dir) / "trials.yaml", &o)) {
      ++reused;  // flown by an earlier, interrupted invocation
    } else {
      jobs.push_back(j);
    }
  }
  std::printf("wingswarm paper: %zu flight(s) of %g s (%zu already flown), %d job(s), into %s",
              planned.size(), options.flight_duration, reused, std::max(1, options.jobs),
              options.out_dir.c_str());
  if (!planned.empty()) std::printf(", %s", disturbance_text(planned.front()).c_str());
  std::printf("\n");
  std::fflush(stdout);
  jobs = interleave_maneuvers(jobs);
  const std::string exe = own_executable();
  std::map<std::string, std::size_t> left;
  for (const FlightJob& j : jobs) ++left[j.key];
  ProgressBar bar(jobs.size(), options.jobs, options.progress);
  std::map<pid_t, std::pair<std::size_t, Clock::time_point>> running;
  std::size_t next = 0;
  int failed = 0;
  while (next < jobs.size() || !running.empty()) {
    while (next < jobs.size() && static_cast<int>(running.size()) < std::max(1, options.jobs)) {
      const FlightJob& j = jobs[next];
      fs::remove_all(j.dir);  // a partial run folder of an interrupted flight
      fs::create_directories(j.dir);
      std::vector<std::string> argv = {
          exe,        "paper-flight",           "--scenario", j.scenario,
          "--planes", std::to_string(j.planes), "--duration", exact_number(j.duration),
          "--seed",   std::to_string(j.seed),   "--out",      j.dir,
          "--model-error", exact_number(j.model_error), "--gust", exact_number(j.gust_sigma)};
      if (!options.aircraft.empty()) {
        argv.push_back("--aircraft");
        argv.push_back(options.aircraft);
      }
      const pid_t pid = spawn_process(argv, j.dir + "/flight.log");
      running[pid] = {next, Clock::now()};
      ++next;
    }
    int rc = 0;
    const pid_t pid = wait_any_child(&rc);
    if (pid < 0) break;
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const FlightJob& j = jobs[it->second.first];
    const double secs = seconds_since(it->second.second);
    running.erase(it);
    --left[j.key];
    if (rc != 0) {
      ++failed;
      std::fprintf(stderr, "\nwingswarm paper: flight %s failed (exit %d), see %s/flight.log\n",
                   j.dir.c_str(), rc, j.dir.c_str());
    }
    bar.done(j, secs, rc == 0, left);
  }
  if (options.fly_only) {
    if (failed > 0) {
      std::fprintf(stderr, "wingswarm paper: %d flight(s) failed\n", failed);
      return 1;
    }
    return 0;
  }
  const std::vector<FlightOutcome> outcomes = collect_outcomes({options.out_dir});
  if (!outcomes.empty()) write_study_files(outcomes, options);
  if (options.report && !outcomes.empty()) write_flights_report(options);
  if (failed > 0) {
    std::fprintf(stderr, "wingswarm paper: %d flight(s) failed\n", failed);
    return 1;
  }
  return 0;
}

std::vector<FlightJob> missing_flights(const PaperStudyOptions& options) {
  PaperStudyOptions all = options;
  all.shard_index = 1;
  all.shard_count = 1;
  std::vector<FlightJob> missing;
  for (const FlightJob& j : plan_study(all)) {
    FlightOutcome o;
    if (!read_outcome(fs::path(j.dir) / "trials.yaml", &o)) missing.push_back(j);
  }
  return missing;
}

std::vector<std::string> study_arguments(const PaperStudyOptions& o) {
  std::vector<std::string> a = {"--flight-duration", exact_number(o.flight_duration)};
  if (o.seed_from > 0) {
    a.insert(a.end(), {"--seeds", std::to_string(o.seed_from) + "-" + std::to_string(o.seed_to)});
  } else if (o.flights > 0) {
    a.insert(a.end(), {"--flights", std::to_string(o.flights)});
  }
  for (const std::string& m : o.scenarios) a.insert(a.end(), {"--maneuvers", m});
  if (!o.aircraft.empty()) a.insert(a.end(), {"--aircraft", fs::absolute(o.aircraft).string()});
  if (o.model_error) a.insert(a.end(), {"--model-error", exact_number(*o.model_error)});
  if (o.gust_sigma) a.insert(a.end(), {"--gust", exact_number(*o.gust_sigma)});
  a.insert(a.end(), {"--split-seed", std::to_string(o.split_seed)});
  return a;
}

}  // namespace wingswarm::analysis
