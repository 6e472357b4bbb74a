#include "run_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace wingswarm::analysis {
namespace metrics = core::metrics;

core::FlightTrials count_trials(const std::vector<metrics::PlanDeviation>& deviations,
                                const std::string& name) {
  core::FlightTrials trials;
  trials.name = name;
  for (const metrics::PlanDeviation& d : deviations) {
    if (!d.complete) continue;
    ++trials.trials;
    if (d.left_tube) ++trials.violations;
  }
  return trials;
}

namespace {

// The samples of a track at which the controller tracked a plan.
metrics::PlaneTrack tracked_samples(const metrics::PlaneTrack& track,
                                    const std::vector<bool>& tracking) {
  metrics::PlaneTrack out;
  out.plane = track.plane;
  for (std::size_t k = 0; k < track.t.size(); ++k) {
    if (!tracking[k]) continue;
    out.t.push_back(track.t[k]);
    out.x.push_back(track.x[k]);
    out.v_W.push_back(track.v_W[k]);
  }
  return out;
}

}  // namespace

RunAnalysis analyse_run(const RunFolder& run, const AnalysisSettings& settings) {
  RunAnalysis a;
  a.name = run.name;
  a.path = run.path;
  a.config = run.config;
  a.span = run.aircraft.span;
  a.mass = run.aircraft.mass;
  a.aircraft_name = run.aircraft.name;
  a.counts = run.counts;
  const metrics::FlightRecord& flight = run.flight;
  flight.validate();
  a.t = flight.planes.front().t;
  a.flown = a.t.empty() ? 0.0 : a.t.back() - a.t.front();

  a.tube = settings.tube;
  if (a.tube.interval <= 0.0) a.tube.interval = run.config.replan_interval;
  if (a.tube.rho < 0.0) a.tube.rho = run.config.tube_radius;

  const core::AirframeBox box = core::AirframeBox::of(run.aircraft);
  a.distances = metrics::distance_stats(flight);
  a.pair_distances = metrics::pairwise_distances(flight);
  a.crossings = metrics::pair_crossings(flight, settings.crossing_enter, settings.crossing_rearm);
  a.contacts = metrics::collisions(flight, core::AirframeShape::of(run.aircraft));
  a.hull_contacts = metrics::collisions(flight, box).size();
  for (const metrics::ViolationCounts& v : metrics::violations(flight, run.config.geofence)) {
    a.violations.altitude += v.altitude;
    a.violations.geofence += v.geofence;
    a.violations.time_outside += v.time_outside;
  }
  a.mean_aoa = metrics::mean_angle_of_attack(flight, settings.min_airspeed);

  a.trials.name = run.name;
  for (const metrics::PlaneTrack& track : flight.planes) {
    std::vector<metrics::PlanRecord> own;
    for (const metrics::PlanRecord& p : run.plans) {
      if (p.plane == track.plane) own.push_back(p);
    }
    // The eCDF is of the errors while a plan was tracked (not while the fallback flew).
    const std::size_t index = a.plane_trials.size();
    const std::vector<double> errors = metrics::tracking_errors(
        run.tracking.empty() ? track : tracked_samples(track, run.tracking[index]), own);
    a.tracking_errors.insert(a.tracking_errors.end(), errors.begin(), errors.end());
    const std::vector<metrics::PlanDeviation> dev = metrics::plan_deviations(track, own, a.tube);
    a.deviations.insert(a.deviations.end(), dev.begin(), dev.end());
    a.plane_trials.push_back(count_trials(dev, run.name + "/plane " + std::to_string(track.plane)));
    a.trials.trials += a.plane_trials.back().trials;
    a.trials.violations += a.plane_trials.back().violations;

    a.plane_ids.push_back(track.plane);
    std::vector<Eigen::Vector3d> p;
    p.reserve(track.x.size());
    for (const core::StateVector& x : track.x) p.emplace_back(x.head<3>());
    a.positions.push_back(std::move(p));
  }
  a.sed = metrics::swarm_energy_density(flight, run.aircraft.mass, box);
  a.sed_stats = metrics::energy_density_stats(a.sed);
  a.mass_stats = metrics::mass_density_stats(a.sed);
  return a;
}

BoundStudy bound_study(std::vector<core::FlightTrials> units, std::string units_name,
                       double bound_fraction, int folds, std::uint64_t seed, double delta) {
  BoundStudy s;
  s.units = std::move(units_name);
  s.unit_trials = std::move(units);
  s.all = core::HoeffdingBound::from(s.unit_trials, delta);
  if (s.unit_trials.size() >= 2) {
    // A split whose bound side has no trial (units without complete plans) has no bound.
    try {
      s.split = core::split_validate(s.unit_trials, bound_fraction, seed, delta);
      s.has_split = true;
    } catch (const std::invalid_argument&) {
      s.has_split = false;
    }
    const int n = std::min(folds, static_cast<int>(s.unit_trials.size()));
    try {
      s.folds = core::cross_validate(s.unit_trials, 1, n, seed, delta);
    } catch (const std::invalid_argument&) {
      s.folds.clear();
    }
  }
  return s;
}

std::vector<ScenarioSummary> summarise(const std::vector<RunAnalysis>& runs,
                                       const AnalysisSettings& settings) {
  std::vector<ScenarioSummary> out;
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string key = runs[i].config.key();
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, out.size()).first;
      out.push_back({});
      out.back().key = key;
      out.back().scenario = runs[i].config.scenario;
      out.back().planes = runs[i].config.planes;
    }
    out[it->second].runs.push_back(i);
  }
  for (ScenarioSummary& s : out) {
    s.min_distance = std::numeric_limits<double>::infinity();
    double samples = 0.0, sed_samples = 0.0;
    std::vector<double> errors;
    std::vector<core::FlightTrials> flights, planes;
    for (std::size_t i : s.runs) {
      const RunAnalysis& r = runs[i];
      const double n = r.flown;  // the metrics' means are time means
      s.flown += r.flown;
      if (r.distances.min_distance < s.min_distance) {
        s.min_distance = r.distances.min_distance;
        s.min_distance_run = r.name;
      }
      s.mean_closest_pair += n * r.distances.mean_closest_pair;
      s.mean_aoa += n * r.mean_aoa;
      samples += n;
      const double ns = r.flown;
      s.sed_mean += ns * r.sed_stats.mean;
      s.mass_mean += ns * r.mass_stats.mean;
      sed_samples += ns;
      s.sed_max = std::max(s.sed_max, r.sed_stats.max);
      s.mass_max = std::max(s.mass_max, r.mass_stats.max);
      s.collisions += r.contacts.size();
      s.sim_collisions += r.counts.sim_collisions;
      s.hull_contacts += r.hull_contacts;
      s.sim_hull_contacts += r.counts.sim_hull_contacts;
      s.crossings += r.crossings;
      s.altitude += r.violations.altitude;
      s.geofence += r.violations.geofence;
      s.solves += r.counts.solves;
      s.overruns += r.counts.overruns;
      s.failed += r.counts.failed;
      s.wall_time += r.counts.wall_time;
      s.rho = r.tube.rho;
      errors.insert(errors.end(), r.tracking_errors.begin(), r.tracking_errors.end());
      flights.push_back(r.trials);
      planes.insert(planes.end(), r.plane_trials.begin(), r.plane_trials.end());
    }
    if (samples > 0.0) {
      s.mean_closest_pair /= samples;
      s.mean_aoa /= samples;
    }
    if (sed_samples > 0.0) {
      s.sed_mean /= sed_samples;
      s.mass_mean /= sed_samples;
    }
    const metrics::Ecdf ecdf(errors);
    s.tracking_samples = ecdf.size();
    if (ecdf.size() > 0) {
      s.tracking_under_rho = ecdf(s.rho);
      s.tracking_median = ecdf.quantile(0.5);
      s.tracking_p95 = ecdf.quantile(0.95);
      s.tracking_max = ecdf.sorted().back();
    }
    // Cross-validation units: whole flights when there are several, else the planes of one.
    const bool by_flight = flights.size() >= 2;
    std::vector<core::FlightTrials> units = by_flight ? flights : planes;
    std::uint64_t total = 0;
    for (const core::FlightTrials& u : units) total += u.trials;
    if (total > 0) {
      s.has_bound = true;
      s.bound = bound_study(std::move(units), by_flight ? "flights" : "planes of one flight",
                            settings.bound_fraction, settings.folds, settings.seed, settings.delta);
    }
  }
  return out;
}

}  // namespace wingswarm::analysis
