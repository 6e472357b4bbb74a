#include "run_folder_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "csv_table.hpp"
#include "wingswarm/core/flight_model.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::analysis {
namespace fs = std::filesystem;
namespace metrics = core::metrics;

const std::vector<std::string>& state_columns() {
  static const std::vector<std::string> kColumns = {
      "x",      "y",      "z",    "roll", "pitch", "yaw",  "aileron", "elevator",
      "rudder", "thrust", "vx_B", "vy_B", "vz_B",  "wx_B", "wy_B",    "wz_B"};
  return kColumns;
}

namespace {

const std::vector<std::string> kInputColumns = {"u_aileron_rate", "u_elevator_rate",
                                                "u_rudder_rate", "u_throttle"};

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// A whole number that fits an unsigned 32-bit id.
bool is_count(double v) { return v >= 0.0 && v <= 4294967295.0 && v == std::floor(v); }

std::string require_file(const std::string& dir, const std::string& file) {
  const std::string path = (fs::path(dir) / file).string();
  if (!fs::is_regular_file(path)) {
    throw RunFolderError("run folder " + dir + ": missing " + file +
                         " (docs/run-folder.md lists the files of a run folder)");
  }
  return path;
}

// The aircraft file of a run: the recorded path, else the override, else the default one.
std::string aircraft_path(const RunConfig& config, const ReadOptions& options) {
  if (!options.aircraft_override.empty()) return options.aircraft_override;
  if (!config.aircraft_file.empty() && fs::is_regular_file(config.aircraft_file)) {
    return config.aircraft_file;
  }
  return core::default_aircraft_file();
}

RunCounts read_counts(const std::string& dir) {
  RunCounts counts;
  const CsvTable plans =
      read_csv(require_file(dir, "plans.csv"), {{}, {"plane", "usable", "overrun"}});
  const auto& usable = plans.column("usable");
  const auto& overrun = plans.column("overrun");
  counts.solves = plans.rows();
  for (std::size_t r = 0; r < plans.rows(); ++r) {
    if (usable[r] != 0.0)
      ++counts.usable;
    else
      ++counts.failed;
    if (overrun[r] != 0.0) ++counts.overruns;
  }
  const CsvTable events = read_csv(require_file(dir, "events.csv"), {{}, {"t", "plane", "event"}});
  for (double e : events.column("event")) {
    if (e == 2.0) ++counts.sim_collisions;
    if (e == 8.0) ++counts.sim_hull_contacts;
    if (e == 3.0) ++counts.sim_altitude;
    if (e == 4.0) ++counts.sim_geofence;
  }
  const fs::path summary = fs::path(dir) / "summary.yaml";
  if (fs::is_regular_file(summary)) {
    const core::ConfigNode s = core::ConfigNode::load_file(summary.string());
    counts.wall_time = s.number_or("wall_time", 0.0);
    counts.chain_latency_median = s.number_or("chain_latency_median", -1.0);
    counts.chain_latency_p99 = s.number_or("chain_latency_p99", -1.0);
    counts.chain_latency_max = s.number_or("chain_latency_max", -1.0);
    counts.chain_latency_samples =
        static_cast<std::uint64_t>(s.number_or("chain_latency_samples", 0.0));
    counts.chain_latency_candidates =
        static_cast<std::uint64_t>(s.number_or("chain_latency_candidates", 0.0));
  }
  return counts;
}

}  // namespace

RunConfig read_run_config(const std::string& dir) {
  if (!fs::is_directory(dir)) throw RunFolderError("run folder " + dir + ": not a folder");
  const core::ConfigNode root = core::ConfigNode::load_file(require_file(dir, "config.yaml"));
  RunConfig c;
  c.aircraft_file = root.string_or("aircraft_file", "");
  c.seed = static_cast<std::uint64_t>(root.number_in_or("seed", 0, 1.8e19, 0));
  const core::ConfigNode scenario = root["scenario"];
  c.scenario = scenario.string("name");
  c.planes = scenario.integer_in_or("planes", 1, 1000, 1);
  c.duration = scenario.number_in("duration", 0.0, 1e9);
  if (root.has("controller")) {
    const core::ConfigNode ctl = root["controller"];
    c.replan_interval = ctl.number_in_or("replan_interval", 1e-3, 100.0, c.replan_interval);
    c.tube_radius = ctl.number_in_or("tube_radius", 0.0, 100.0, c.tube_radius);
  }
  if (root.has("geofence")) {
    const core::ConfigNode g = root["geofence"];
    const Eigen::VectorXd centre = g["center"].vector(2);
    c.geofence.center = centre;
    c.geofence.size_x = g.number_in("size_x", 0.0, 1e6);
    c.geofence.size_y = g.number_in("size_y", 0.0, 1e6);
    c.geofence.z_min = g.number("z_min");
    c.geofence.z_max = g.number("z_max");
    c.geofence.validate();
  }
  return c;
}

metrics::FlightRecord flight_from_truth(const CsvTable& truth) {
  const auto& t = truth.column("t");
  const auto& plane = truth.column("plane");
  std::vector<const std::vector<double>*> xs;
  for (const std::string& name : state_columns()) xs.push_back(&truth.column(name));
  const std::vector<double>* v[3] = {&truth.column("vx_W"), &truth.column("vy_W"),
                                     &truth.column("vz_W")};
  std::map<std::uint32_t, std::size_t> index;  // plane id -> track
  metrics::FlightRecord flight;
  for (std::size_t r = 0; r < truth.rows(); ++r) {
    if (!is_count(plane[r])) truth.fail(r, "plane", "not a plane number");
    const auto id = static_cast<std::uint32_t>(plane[r]);
    auto it = index.find(id);
    if (it == index.end()) {
      it = index.emplace(id, flight.planes.size()).first;
      flight.planes.push_back({});
      flight.planes.back().plane = id;
    }
    metrics::PlaneTrack& track = flight.planes[it->second];
    if (!track.t.empty() && !(t[r] > track.t.back())) {
      truth.fail(r, "t", "time does not increase for plane " + std::to_string(id));
    }
    track.t.push_back(t[r]);
    core::StateVector x;
    for (int i = 0; i < core::kNx; ++i) x(i) = (*xs[static_cast<std::size_t>(i)])[r];
    track.x.push_back(x);
    track.v_W.emplace_back((*v[0])[r], (*v[1])[r], (*v[2])[r]);
  }
  std::sort(
      flight.planes.begin(), flight.planes.end(),
      [](const metrics::PlaneTrack& a, const metrics::PlaneTrack& b) { return a.plane < b.plane; });
  // One time grid for every plane (the metrics compare planes sample by sample).
  for (const metrics::PlaneTrack& track : flight.planes) {
    const metrics::PlaneTrack& first = flight.planes.front();
    const std::size_t n = std::min(track.t.size(), first.t.size());
    for (std::size_t i = 0; i < n; ++i) {
      if (std::abs(track.t[i] - first.t[i]) > 1e-9) {
        throw CsvError(truth.origin() + ": plane " + std::to_string(track.plane) + " sample " +
                       std::to_string(i) + " at t = " + std::to_string(track.t[i]) + " s, plane " +
                       std::to_string(first.plane) + " at " + std::to_string(first.t[i]) +
                       " s: planes must share one time grid");
      }
    }
    if (track.t.size() != first.t.size()) {
      throw CsvError(truth.origin() + ": plane " + std::to_string(track.plane) + " has " +
                     std::to_string(track.t.size()) + " samples, plane " +
                     std::to_string(first.plane) + " " + std::to_string(first.t.size()));
    }
  }
  return flight;
}

std::vector<metrics::PlanRecord> plans_from_knots(const CsvTable& knots,
                                                  const core::AircraftParameters& aircraft) {
  const core::FlightModel model(aircraft);
  const auto& plane = knots.column("plane");
  const auto& seq = knots.column("sequence");
  const auto& k = knots.column("k");
  const auto& t = knots.column("t");
  std::vector<const std::vector<double>*> xs;
  for (const std::string& name : state_columns()) xs.push_back(&knots.column(name));
  std::vector<const std::vector<double>*> us;
  for (const std::string& name : kInputColumns) us.push_back(&knots.column(name));

  // Rows of one plan are consecutive (the simulator writes a plan at once).
  std::vector<metrics::PlanRecord> plans;
  std::size_t r = 0;
  while (r < knots.rows()) {
    const std::size_t first = r;
    if (!is_count(plane[first])) knots.fail(first, "plane", "not a plane number");
    if (!is_count(seq[first])) knots.fail(first, "sequence", "not a sequence number");
    while (r < knots.rows() && plane[r] == plane[first] && seq[r] == seq[first]) ++r;
    const std::size_t n = r - first;
    if (n < 2) knots.fail(first, "k", "a plan needs at least 2 knots, has " + std::to_string(n));
    std::vector<core::StateVector> x(n);
    std::vector<core::InputVector> u(n);
    std::vector<core::StateVector> xdot(n);
    const double h = (t[r - 1] - t[first]) / static_cast<double>(n - 1);
    if (!(h > 0.0)) knots.fail(r - 1, "t", "knot times do not increase");
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t row = first + j;
      if (k[row] != static_cast<double>(j)) {
        knots.fail(row, "k",
                   "knot " + std::to_string(j) + " expected, found " + std::to_string(k[row]));
      }
      // The collocation's knots are evenly spaced (one free time step h), to the file's 16
      // significant digits (a lab flight's times are Unix times).
      if (std::abs(t[row] - (t[first] + h * static_cast<double>(j))) >
          1e-6 * (1.0 + h) + 2e-15 * std::abs(t[first])) {
        knots.fail(row, "t", "knots are not evenly spaced");
      }
      for (int i = 0; i < core::kNx; ++i) {
        x[j](i) = (*xs[static_cast<std::size_t>(i)])[row];
        if (!std::isfinite(x[j](i)))
          knots.fail(row, state_columns()[static_cast<std::size_t>(i)], "must be finite");
      }
      for (int i = 0; i < core::kNu; ++i) {
        u[j](i) = (*us[static_cast<std::size_t>(i)])[row];
        if (!std::isfinite(u[j](i)))
          knots.fail(row, kInputColumns[static_cast<std::size_t>(i)], "must be finite");
      }
      xdot[j] = model.f(x[j], u[j]);
    }
    metrics::PlanRecord plan;
    plan.plane = static_cast<core::AgentId>(plane[first]);
    plan.sequence = static_cast<std::uint32_t>(seq[first]);
    plan.plan = core::HermiteTrajectory(t[first], h, std::move(x), std::move(u), std::move(xdot));
    plans.push_back(std::move(plan));
  }
  std::stable_sort(plans.begin(), plans.end(),
                   [](const metrics::PlanRecord& a, const metrics::PlanRecord& b) {
                     if (a.plane != b.plane) return a.plane < b.plane;
                     return a.plan.start_time() < b.plan.start_time();
                   });
  return plans;
}

std::vector<std::vector<bool>> tracking_flags(const CsvTable& commands,
                                              const metrics::FlightRecord& flight) {
  const auto& t = commands.column("t");
  const auto& plane = commands.column("plane");
  const auto& tracking = commands.column("tracking");
  std::map<std::uint32_t, std::size_t> index;
  for (std::size_t i = 0; i < flight.planes.size(); ++i) index[flight.planes[i].plane] = i;
  std::vector<std::vector<bool>> flags(flight.planes.size());
  for (std::size_t i = 0; i < flight.planes.size(); ++i) {
    flags[i].assign(flight.planes[i].t.size(), false);
  }
  for (std::size_t r = 0; r < commands.rows(); ++r) {
    if (!is_count(plane[r])) commands.fail(r, "plane", "not a plane number");
    const auto it = index.find(static_cast<std::uint32_t>(plane[r]));
    if (it == index.end()) continue;  // a plane without truth
    const std::vector<double>& times = flight.planes[it->second].t;
    // The command of a control cycle has the time of that cycle's truth sample.
    const auto k = std::lower_bound(times.begin(), times.end(), t[r] - 1e-6) - times.begin();
    if (k < static_cast<std::ptrdiff_t>(times.size()) &&
        std::abs(times[static_cast<std::size_t>(k)] - t[r]) <= 1e-6) {
      flags[it->second][static_cast<std::size_t>(k)] = tracking[r] != 0.0;
    }
  }
  return flags;
}

RunFolder read_run_folder(const std::string& dir, const ReadOptions& options) {
  RunFolder run;
  run.path = dir;
  run.name = fs::path(dir).lexically_normal().filename().string();
  if (run.name.empty())
    run.name = fs::path(dir).lexically_normal().parent_path().filename().string();
  run.config = read_run_config(dir);
  run.aircraft = core::load_aircraft(aircraft_path(run.config, options));

  const std::vector<std::string> truth_columns =
      concat(concat({"t", "plane"}, state_columns()), {"vx_W", "vy_W", "vz_W"});
  const CsvTable truth = read_csv(require_file(dir, "truth.csv"), {truth_columns, truth_columns});
  run.flight = flight_from_truth(truth);
  if (run.flight.planes.empty()) {
    throw RunFolderError("run folder " + dir + ": truth.csv has no samples");
  }

  const std::vector<std::string> knot_columns =
      concat(concat({"plane", "sequence", "t0", "k", "t"}, state_columns()), kInputColumns);
  const CsvTable knots = read_csv(require_file(dir, "plan_knots.csv"),
                                  {knot_columns, {"plane", "sequence", "k", "t"}});
  run.plans = plans_from_knots(knots, run.aircraft);
  run.counts = read_counts(dir);
  const fs::path commands = fs::path(dir) / "commands.csv";
  if (fs::is_regular_file(commands)) {
    run.tracking =
        tracking_flags(read_csv(commands.string(), {{}, {"t", "plane", "tracking"}}), run.flight);
  }
  return run;
}

}  // namespace wingswarm::analysis
