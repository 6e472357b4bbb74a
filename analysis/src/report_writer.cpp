#include "report_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "child_process.hpp"
#include "json_writer.hpp"
#include "paper_reference.hpp"

#ifndef WINGSWARM_ANALYSIS_DIR
#error "WINGSWARM_ANALYSIS_DIR must name the analysis source folder"
#endif

namespace wingswarm::analysis {
namespace fs = std::filesystem;
namespace metrics = core::metrics;

namespace {

void collect_runs(const fs::path& dir, int depth, std::vector<std::string>* out) {
  if (fs::is_regular_file(dir / "config.yaml")) {
    out->push_back(dir.string());
    return;
  }
  if (depth == 0) return;
  std::vector<fs::path> children;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (e.is_directory()) children.push_back(e.path());
  }
  std::sort(children.begin(), children.end());
  for (const fs::path& c : children) collect_runs(c, depth - 1, out);
}

std::ofstream open_out(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot be written");
  f.precision(9);
  return f;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  return buf;
}

// Figure series of one run (the first of its scenario), times since its first truth row (a lab
// flight's are Unix times, which 9 digits would not resolve).
void write_series(const RunAnalysis& r, const std::string& data_dir, const std::string& key) {
  const double t0 = r.t.empty() ? 0.0 : r.t.front();
  {  // positions at 10 Hz of 50 Hz truth
    std::ofstream f = open_out(data_dir + "/traj_" + key + ".csv");
    f << "t,plane,x,y,z\n";
    for (std::size_t p = 0; p < r.positions.size(); ++p) {
      for (std::size_t i = 0; i < r.positions[p].size(); i += 5) {
        const Eigen::Vector3d& q = r.positions[p][i];
        f << r.t[i] - t0 << ',' << r.plane_ids[p] << ',' << q.x() << ',' << q.y() << ',' << q.z()
          << '\n';
      }
    }
  }
  if (!r.pair_distances.empty()) {
    std::ofstream f = open_out(data_dir + "/dist_" + key + ".csv");
    f << 't';
    for (const metrics::PairDistances& d : r.pair_distances) {
      f << ',' << r.plane_ids[static_cast<std::size_t>(d.a)] << '-'
        << r.plane_ids[static_cast<std::size_t>(d.b)];
    }
    f << '\n';
    for (std::size_t i = 0; i < r.t.size(); ++i) {
      f << r.t[i] - t0;
      for (const metrics::PairDistances& d : r.pair_distances) f << ',' << d.distance[i];
      f << '\n';
    }
  }
  {
    std::ofstream f = open_out(data_dir + "/sed_" + key + ".csv");
    f << "t,volume,kinetic_energy,energy_density,mass_density\n";
    for (const metrics::SwarmDensitySample& s : r.sed) {
      f << s.t - t0 << ',' << s.volume << ',' << s.kinetic_energy << ',' << s.energy_density << ','
        << s.mass_density << '\n';
    }
  }
}

void write_ecdf(const std::vector<RunAnalysis>& runs, const ScenarioSummary& s,
                const std::string& data_dir) {
  std::vector<double> errors;
  for (std::size_t i : s.runs) {
    errors.insert(errors.end(), runs[i].tracking_errors.begin(), runs[i].tracking_errors.end());
  }
  const metrics::Ecdf ecdf(std::move(errors));
  std::ofstream f = open_out(data_dir + "/ecdf_" + s.key + ".csv");
  f << "error,F\n";
  const std::vector<double>& v = ecdf.sorted();
  const std::size_t step = std::max<std::size_t>(1, v.size() / 4000);
  for (std::size_t i = 0; i < v.size(); i += step) {
    f << v[i] << ',' << static_cast<double>(i + 1) / static_cast<double>(v.size()) << '\n';
  }
  if (!v.empty()) f << v.back() << ",1\n";
}

void write_folds(const ScenarioSummary& s, const std::string& data_dir) {
  std::ofstream f = open_out(data_dir + "/crossval_" + s.key + ".csv");
  f << "fold,held_out,bound,bound_trials,held_out_mean,held_out_trials,holds\n";
  for (std::size_t k = 0; k < s.bound.folds.size(); ++k) {
    const core::CrossValidationFold& fold = s.bound.folds[k];
    std::string held;
    for (std::size_t j : fold.held_out_flights) {
      held += (held.empty() ? "" : " ") + s.bound.unit_trials[j].name;
    }
    std::replace(held.begin(), held.end(), ',', ';');
    f << k + 1 << ',' << held << ',' << fold.bound.bound << ',' << fold.bound.trials << ','
      << fold.held_out_mean << ',' << fold.held_out_trials << ',' << (fold.holds ? 1 : 0) << '\n';
  }
}

void json_bound(JsonWriter* j, std::string_view key, const core::HoeffdingBound& b) {
  j->begin_object(key)
      .value("trials", b.trials)
      .value("violations", b.violations)
      .value("sample_mean", b.sample_mean)
      .value("delta", b.delta)
      .value("bound", b.bound)
      .end_object();
}

void json_scenario(JsonWriter* j, const ScenarioSummary& s, const std::vector<RunAnalysis>& runs) {
  j->begin_object()
      .value("key", s.key)
      .value("scenario", s.scenario)
      .value("planes", s.planes)
      .value("runs", static_cast<std::uint64_t>(s.runs.size()))
      .value("first_run", runs[s.runs.front()].name)
      .value("flown", s.flown)
      .value("min_distance", s.min_distance)
      .value("min_distance_run", s.min_distance_run)
      .value("mean_closest_pair", s.mean_closest_pair)
      .value("mean_aoa", s.mean_aoa)
      .value("sed_mean", s.sed_mean)
      .value("sed_max", s.sed_max)
      .value("mass_mean", s.mass_mean)
      .value("mass_max", s.mass_max)
      .value("collisions", s.collisions)
      .value("sim_collisions", s.sim_collisions)
      .value("hull_contacts", s.hull_contacts)
      .value("sim_hull_contacts", s.sim_hull_contacts)
      .value("crossings", s.crossings)
      .value("altitude_violations", s.altitude)
      .value("geofence_violations", s.geofence)
      .value("solves", s.solves)
      .value("overruns", s.overruns)
      .value("failed_solves", s.failed)
      .value("wall_time", s.wall_time)
      .value("rho", s.rho)
      .value("tracking_samples", s.tracking_samples)
      .value("tracking_under_rho", s.tracking_under_rho)
      .value("tracking_median", s.tracking_median)
      .value("tracking_p95", s.tracking_p95)
      .value("tracking_max", s.tracking_max)
      .value("has_bound", s.has_bound);
  if (s.has_bound) {
    j->begin_object("bound").value("units", s.bound.units);
    j->value("unit_count", static_cast<std::uint64_t>(s.bound.unit_trials.size()));
    json_bound(j, "all", s.bound.all);
    j->value("has_split", s.bound.has_split);
    if (s.bound.has_split) {
      json_bound(j, "split_bound", s.bound.split.bound);
      j->value("held_out_trials", s.bound.split.held_out_trials)
          .value("held_out_violations", s.bound.split.held_out_violations)
          .value("held_out_mean", s.bound.split.held_out_mean)
          .value("holds", s.bound.split.holds);
    }
    std::uint64_t holding = 0;
    for (const core::CrossValidationFold& f : s.bound.folds) holding += f.holds ? 1 : 0;
    j->value("folds", static_cast<std::uint64_t>(s.bound.folds.size()))
        .value("folds_holding", holding)
        .end_object();
  }
  if (const paper::FlightNumbers* p = paper::flight(s.key)) {
    j->begin_object("paper")
        .value("min_distance", p->min_distance)
        .value("mean_closest_pair", p->mean_closest_pair)
        .value("mean_aoa", p->mean_aoa)
        .value("sed_time_average", p->sed_time_average)
        .value("mass_density_mean", p->mass_density_mean)
        .value("mass_density_max", p->mass_density_max)
        .end_object();
  }
  if (const paper::BoundNumbers* p = paper::bound(s.key)) {
    j->begin_object("paper_bound")
        .value("bound", p->bound)
        .value("bound_trials", p->bound_trials)
        .value("sample_mean", p->sample_mean)
        .value("check_trials", p->check_trials)
        .end_object();
  }
  j->end_object();
}

void json_run(JsonWriter* j, const RunAnalysis& r) {
  j->begin_object()
      .value("name", r.name)
      .value("path", r.path)
      .value("key", r.config.key())
      .value("seed", r.config.seed)
      .value("duration", r.config.duration)
      .value("flown", r.flown)
      .value("min_distance", r.distances.min_distance)
      .value("min_time", r.distances.min_time)
      .value("mean_closest_pair", r.distances.mean_closest_pair)
      .value("mean_aoa", r.mean_aoa)
      .value("sed_mean", r.sed_stats.mean)
      .value("sed_max", r.sed_stats.max)
      .value("mass_mean", r.mass_stats.mean)
      .value("mass_max", r.mass_stats.max)
      .value("trials", r.trials.trials)
      .value("violations", r.trials.violations)
      .value("collisions", static_cast<std::uint64_t>(r.contacts.size()))
      .value("sim_collisions", r.counts.sim_collisions)
      .value("hull_contacts", r.hull_contacts)
      .value("sim_hull_contacts", r.counts.sim_hull_contacts)
      .value("crossings", r.crossings)
      .value("altitude_violations", r.violations.altitude)
      .value("geofence_violations", r.violations.geofence)
      .value("solves", r.counts.solves)
      .value("overruns", r.counts.overruns)
      .value("failed_solves", r.counts.failed)
      .value("wall_time", r.counts.wall_time)
      .value("chain_latency_median", r.counts.chain_latency_median)
      .value("chain_latency_p99", r.counts.chain_latency_p99)
      .value("chain_latency_max", r.counts.chain_latency_max)
      .value("chain_latency_samples", r.counts.chain_latency_samples)
      .value("chain_latency_candidates", r.counts.chain_latency_candidates)
      .end_object();
}

}  // namespace

std::vector<std::string> expand_run_dirs(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    if (!fs::is_directory(p)) throw RunFolderError("run folder " + p + ": not a folder");
    const std::size_t before = out.size();
    collect_runs(p, 3, &out);
    if (out.size() == before) {
      throw RunFolderError("run folder " + p + ": missing config.yaml, and no run folder below it");
    }
  }
  return out;
}

std::string renderer_python() {
  const char* env = std::getenv("WINGSWARM_PYTHON");
  return env != nullptr && *env != '\0' ? env : "/usr/bin/python3";
}

std::string renderer_script() {
  const char* env = std::getenv("WINGSWARM_REPORT_SCRIPT");
  return env != nullptr && *env != '\0'
             ? env
             : std::string(WINGSWARM_ANALYSIS_DIR) + "/report/render_report.py";
}

void write_report_data(const std::vector<RunAnalysis>& runs,
                       const std::vector<ScenarioSummary>& scenarios, const ReportOptions& options,
                       const std::string& data_dir) {
  fs::create_directories(data_dir);
  const RunAnalysis& first = runs.front();
  JsonWriter j;
  j.begin_object()
      .value("title", options.title)
      .value("generated", utc_now())
      .value("rho", first.tube.rho)
      .value("epsilon", first.tube.epsilon)
      .value("interval", first.tube.interval)
      .value("delta", options.analysis.delta)
      .value("bound_fraction", options.analysis.bound_fraction)
      .value("crossing_enter", options.analysis.crossing_enter)
      .value("crossing_rearm", options.analysis.crossing_rearm);
  j.begin_object("aircraft")
      .value("name", first.aircraft_name)
      .value("file", first.config.aircraft_file)
      .value("span", first.span)
      .value("mass", first.mass)
      .end_object();
  j.begin_array("approx_sed");
  for (const paper::ApproxSed& a : paper::kApproxSed) {
    const Eigen::Vector3d dims(a.dims[0], a.dims[1], a.dims[2]);
    j.begin_object()
        .value("name", a.name)
        .value("agents", a.agents)
        .value("mass", a.mass)
        .value("speed", a.speed)
        .numbers("dims", {a.dims[0], a.dims[1], a.dims[2]})
        .value("ours", metrics::box_energy_density(a.agents, a.mass, a.speed, dims))
        .value("paper", a.paper)
        .end_object();
  }
  j.end_array();
  j.begin_object("paper_hardware")
      .value("seconds", paper::kHardwareSeconds)
      .value("crossings", paper::kHardwareCrossings)
      .value("collisions", paper::kHardwareCollisions)
      .value("altitude_violations", paper::kHardwareAltitudeViolations)
      .value("tracking_under_rho", paper::kTrackingUnderRho)
      .end_object();
  j.begin_array("scenarios");
  for (const ScenarioSummary& s : scenarios) json_scenario(&j, s, runs);
  j.end_array();
  j.begin_array("runs");
  for (const RunAnalysis& r : runs) json_run(&j, r);
  j.end_array();
  j.end_object();
  std::ofstream f = open_out(data_dir + "/metrics.json");
  f << j.str() << '\n';

  for (const ScenarioSummary& s : scenarios) {
    write_series(runs[s.runs.front()], data_dir, s.key);
    write_ecdf(runs, s, data_dir);
    if (s.has_bound) write_folds(s, data_dir);
  }
}

ReportResult write_report(const std::vector<std::string>& run_dirs, const ReportOptions& options) {
  if (run_dirs.empty()) throw RunFolderError("report: no run folder given");
  std::vector<RunAnalysis> runs;
  runs.reserve(run_dirs.size());
  for (const std::string& dir : run_dirs) {
    runs.push_back(analyse_run(read_run_folder(dir, options.read), options.analysis));
  }
  const std::vector<ScenarioSummary> scenarios = summarise(runs, options.analysis);
  const std::string out = options.out_dir;
  const std::string data_dir = (fs::path(out) / "data").string();
  fs::create_directories(out);
  write_report_data(runs, scenarios, options, data_dir);

  ReportResult result;
  result.runs = runs.size();
  result.data_file = data_dir + "/metrics.json";
  result.markdown = (fs::path(out) / "report.md").string();
  result.html = (fs::path(out) / "report.html").string();
  if (!options.render) return result;

  const std::string log = (fs::path(out) / "render.log").string();
  fs::remove(log);
  const pid_t pid =
      spawn_process({renderer_python(), renderer_script(), "--data", data_dir, "--out", out}, log);
  const int rc = wait_child(pid);
  if (rc != 0) {
    std::ifstream in(log);
    std::ostringstream text;
    text << in.rdbuf();
    throw std::runtime_error("report renderer " + renderer_script() + " (" + renderer_python() +
                             ") failed with exit code " + std::to_string(rc) + ":\n" + text.str());
  }
  return result;
}

}  // namespace wingswarm::analysis
