#include "wingswarm/core/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "wingswarm/core/frames.hpp"

// Reentrant qhull's C API. Last: it defines macros such as True and False.
#include <libqhull_r/libqhull_r.h>

namespace wingswarm::core::metrics {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Times that differ by less than this are the same sample time [s] (grids are written as text).
constexpr double kTimeTolerance = 1e-9;

std::string plane_name(const FlightRecord& flight, std::size_t i) {
  return "plane " + std::to_string(i) + " (id " + std::to_string(flight.planes[i].plane) + ")";
}

[[noreturn]] void invalid_sample(const FlightRecord& flight, std::size_t i, std::size_t k,
                                 const std::string& what) {
  throw std::invalid_argument("FlightRecord: " + plane_name(flight, i) + ", sample " +
                              std::to_string(k) + ": " + what);
}

Eigen::Vector3d position(const StateVector& x) { return x.segment<3>(ix::kPx); }

AirframePose pose_of(const StateVector& x) {
  AirframePose pose;
  pose.p_W = position(x);
  pose.r_WB = rotation_matrix(x.segment<3>(ix::kRoll));
  return pose;
}

/// Time mean of a series sampled at t (trapezoidal rule over [t.front(), t.back()]); the plain
/// mean when the samples span no time; 0 when empty.
double time_mean(const std::vector<double>& t, const std::vector<double>& value) {
  if (value.empty()) return 0.0;
  const double duration = t.back() - t.front();
  if (value.size() == 1 || !(duration > 0.0)) {
    double sum = 0.0;
    for (double v : value) sum += v;
    return sum / static_cast<double>(value.size());
  }
  double integral = 0.0;
  for (std::size_t k = 1; k < value.size(); ++k) {
    integral += 0.5 * (value[k - 1] + value[k]) * (t[k] - t[k - 1]);
  }
  return integral / duration;
}

/// Plans of one plane that can be sampled, ordered by start time (then sequence).
std::vector<const PlanRecord*> plans_of(AgentId plane, const std::vector<PlanRecord>& plans) {
  std::vector<const PlanRecord*> out;
  for (const PlanRecord& p : plans) {
    if (p.plane == plane && !p.plan.empty()) out.push_back(&p);
  }
  std::stable_sort(out.begin(), out.end(), [](const PlanRecord* a, const PlanRecord* b) {
    if (a->plan.start_time() != b->plan.start_time()) {
      return a->plan.start_time() < b->plan.start_time();
    }
    return a->sequence < b->sequence;
  });
  return out;
}

double plan_error(const PlaneTrack& track, std::size_t k, const HermiteTrajectory& plan) {
  return (position(track.x[k]) - position(plan.state(track.t[k]))).norm();
}

void check_track(const PlaneTrack& track) {
  if (track.x.size() != track.t.size()) {
    throw std::invalid_argument("PlaneTrack of plane " + std::to_string(track.plane) +
                                ": x and t differ in size");
  }
}

}  // namespace

void FlightRecord::validate() const {
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const PlaneTrack& p = planes[i];
    const std::size_t n = p.t.size();
    for (const auto& [name, size] : {std::pair<const char*, std::size_t>{"x", p.x.size()},
                                     std::pair<const char*, std::size_t>{"v_W", p.v_W.size()}}) {
      if (size != n) {
        invalid_sample(*this, i, std::min(n, size),
                       std::string(name) + " has " + std::to_string(size) + " samples but t has " +
                           std::to_string(n));
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      if (!std::isfinite(p.t[k])) invalid_sample(*this, i, k, "time is not finite");
      if (k > 0 && !(p.t[k] > p.t[k - 1])) {
        std::ostringstream what;
        what << "time " << p.t[k] << " does not increase over " << p.t[k - 1];
        invalid_sample(*this, i, k, what.str());
      }
    }
    if (i == 0) continue;
    const std::vector<double>& grid = planes.front().t;
    if (n != grid.size()) {
      invalid_sample(*this, i, std::min(n, grid.size()),
                     "time grid differs from plane 0's: " + std::to_string(n) + " samples, not " +
                         std::to_string(grid.size()));
    }
    for (std::size_t k = 0; k < n; ++k) {
      if (std::abs(p.t[k] - grid[k]) > kTimeTolerance * std::max(1.0, std::abs(grid[k]))) {
        std::ostringstream what;
        what << "time " << p.t[k] << " differs from plane 0's " << grid[k];
        invalid_sample(*this, i, k, what.str());
      }
    }
  }
}

std::vector<PairDistances> pairwise_distances(const FlightRecord& flight) {
  flight.validate();
  const int n = static_cast<int>(flight.planes.size());
  const std::size_t samples = flight.samples();
  std::vector<PairDistances> out;
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      PairDistances pair;
      pair.a = a;
      pair.b = b;
      pair.distance.resize(samples);
      const PlaneTrack& ta = flight.planes[static_cast<std::size_t>(a)];
      const PlaneTrack& tb = flight.planes[static_cast<std::size_t>(b)];
      for (std::size_t k = 0; k < samples; ++k) {
        pair.distance[k] = (position(ta.x[k]) - position(tb.x[k])).norm();
      }
      out.push_back(std::move(pair));
    }
  }
  return out;
}

DistanceStats distance_stats(const FlightRecord& flight) {
  const std::vector<PairDistances> pairs = pairwise_distances(flight);
  DistanceStats stats;
  stats.min_distance = kInf;
  if (pairs.empty() || flight.samples() == 0) {
    stats.mean_closest_pair = kInf;  // the smallest of no distances
    return stats;
  }
  const std::vector<double>& t = flight.planes.front().t;
  std::vector<double> closest(flight.samples(), kInf);
  for (const PairDistances& pair : pairs) {
    for (std::size_t k = 0; k < closest.size(); ++k) {
      const double d = pair.distance[k];
      closest[k] = std::min(closest[k], d);
      if (d < stats.min_distance) {
        stats.min_distance = d;
        stats.min_time = t[k];
        stats.min_a = pair.a;
        stats.min_b = pair.b;
      }
    }
  }
  stats.mean_closest_pair = time_mean(t, closest);
  return stats;
}

std::uint64_t pair_crossings(const FlightRecord& flight, double enter, double rearm) {
  if (!(enter > 0.0) || !(rearm >= enter)) {
    throw std::invalid_argument("pair_crossings: need 0 < enter <= rearm");
  }
  std::uint64_t crossings = 0;
  for (const PairDistances& pair : pairwise_distances(flight)) {
    // Armed from the start: a pair that begins the flight within `enter` counts once.
    bool armed = true;
    for (double d : pair.distance) {
      if (armed && d < enter) {
        ++crossings;
        armed = false;
      } else if (!armed && d > rearm) {
        armed = true;
      }
    }
  }
  return crossings;
}

std::vector<Contact> collisions(const FlightRecord& flight, const AirframeBox& box) {
  return collisions(flight, AirframeShape::box_only(box));
}

std::vector<Contact> collisions(const FlightRecord& flight, const AirframeShape& shape) {
  flight.validate();
  const std::size_t n = flight.planes.size();
  std::vector<Contact> out;
  std::vector<char> touching(n * n, 0);
  for (std::size_t k = 0; k < flight.samples(); ++k) {
    for (std::size_t a = 0; a < n; ++a) {
      const StateVector& xa = flight.planes[a].x[k];
      const AirframePose pa = pose_of(xa);
      for (std::size_t b = a + 1; b < n; ++b) {
        const StateVector& xb = flight.planes[b].x[k];
        const bool now = airframes_intersect(shape, pa, shape, pose_of(xb));
        char& was = touching[a * n + b];
        if (now && was == 0) {
          out.push_back({flight.planes[a].t[k], static_cast<int>(a), static_cast<int>(b),
                         (position(xa) - position(xb)).norm()});
        }
        was = now ? 1 : 0;
      }
    }
  }
  return out;
}

std::vector<ViolationCounts> violations(const FlightRecord& flight, const Geofence& fence) {
  flight.validate();
  fence.validate();
  std::vector<ViolationCounts> out;
  out.reserve(flight.planes.size());
  for (const PlaneTrack& track : flight.planes) {
    GeofenceMonitor monitor(fence);
    for (std::size_t k = 0; k < track.t.size(); ++k) {
      // Each sample stands for the interval since the previous one.
      const double dt = k == 0 ? 0.0 : track.t[k] - track.t[k - 1];
      monitor.update(track.t[k], dt, position(track.x[k]));
    }
    out.push_back(
        {monitor.altitude_violations(), monitor.horizontal_violations(), monitor.time_outside()});
  }
  return out;
}

double angle_of_attack(const StateVector& x) { return std::atan2(-x(ix::kVz), x(ix::kVx)); }

double mean_angle_of_attack(const FlightRecord& flight, double min_airspeed) {
  flight.validate();
  double sum = 0.0;
  std::size_t count = 0;
  for (const PlaneTrack& track : flight.planes) {
    for (const StateVector& x : track.x) {
      if (x.segment<3>(ix::kVx).norm() >= min_airspeed) {
        sum += angle_of_attack(x);
        ++count;
      }
    }
  }
  return count == 0 ? 0.0 : sum / static_cast<double>(count);
}

std::vector<double> tracking_errors(const PlaneTrack& track, const std::vector<PlanRecord>& plans) {
  check_track(track);
  const std::vector<const PlanRecord*> own = plans_of(track.plane, plans);
  std::vector<double> errors;
  errors.reserve(track.t.size());
  std::size_t next = 0;  // first plan that has not started yet
  for (std::size_t k = 0; k < track.t.size(); ++k) {
    // A plan starting at a sample's time up to rounding is already the one tracked there.
    while (next < own.size() && own[next]->plan.start_time() <= track.t[k] + kTimeTolerance) {
      ++next;
    }
    if (next == 0) continue;  // before the first plan
    errors.push_back(plan_error(track, k, own[next - 1]->plan));
  }
  return errors;
}

std::vector<PlanDeviation> plan_deviations(const PlaneTrack& track,
                                           const std::vector<PlanRecord>& plans,
                                           const TubeSettings& tube) {
  check_track(track);
  if (!(tube.rho > 0.0) || !(tube.epsilon >= 0.0) || !(tube.interval > 0.0)) {
    throw std::invalid_argument("TubeSettings: need rho > 0, epsilon >= 0 and interval > 0");
  }
  const std::vector<double>& t = track.t;
  std::vector<PlanDeviation> out;
  for (const PlanRecord* record : plans_of(track.plane, plans)) {
    PlanDeviation dev;
    dev.plane = record->plane;
    dev.sequence = record->sequence;
    dev.t0 = record->plan.start_time();
    const double mid = dev.t0 + tube.interval + kTimeTolerance;
    const double end = dev.t0 + 2.0 * tube.interval + kTimeTolerance;
    dev.complete = !t.empty() && t.front() <= dev.t0 + kTimeTolerance &&
                   t.back() >= end - 2.0 * kTimeTolerance;
    auto k = static_cast<std::size_t>(
        std::lower_bound(t.begin(), t.end(), dev.t0 - kTimeTolerance) - t.begin());
    for (; k < t.size() && t[k] <= end; ++k) {
      const double e = plan_error(track, k, record->plan);
      double& worst = t[k] <= mid ? dev.max_error_first : dev.max_error_second;
      worst = std::max(worst, e);
    }
    // Computed on what was flown also for incomplete windows; only complete ones are trials.
    dev.left_tube =
        dev.max_error_first > tube.rho || dev.max_error_second > tube.rho + tube.epsilon;
    out.push_back(dev);
  }
  return out;
}

Ecdf::Ecdf(std::vector<double> samples) : sorted_(std::move(samples)) {
  sorted_.erase(
      std::remove_if(sorted_.begin(), sorted_.end(), [](double v) { return std::isnan(v); }),
      sorted_.end());
  std::sort(sorted_.begin(), sorted_.end());
}

double Ecdf::operator()(double x) const {
  if (sorted_.empty()) return 0.0;
  const auto at_most = std::upper_bound(sorted_.begin(), sorted_.end(), x) - sorted_.begin();
  return static_cast<double>(at_most) / static_cast<double>(sorted_.size());
}

double Ecdf::quantile(double q) const {
  if (!(q > 0.0 && q <= 1.0)) throw std::invalid_argument("Ecdf::quantile: q must be in (0, 1]");
  if (sorted_.empty()) throw std::invalid_argument("Ecdf::quantile: the sample is empty");
  const auto n = static_cast<double>(sorted_.size());
  // The smallest k with k / n >= q; the slack keeps q = k / n from rounding up to k + 1.
  const double k = std::ceil(q * n - 1e-9);
  const auto index = static_cast<std::size_t>(std::clamp(k, 1.0, n)) - 1;
  return sorted_[index];
}

std::vector<SwarmDensitySample> swarm_energy_density(const FlightRecord& flight, double mass,
                                                     const AirframeBox& box) {
  if (!(mass >= 0.0) || !std::isfinite(mass)) {
    throw std::invalid_argument("swarm_energy_density: mass must be finite and >= 0");
  }
  flight.validate();
  std::vector<SwarmDensitySample> out;
  out.reserve(flight.samples());
  std::vector<Eigen::Vector3d> corners;
  for (std::size_t k = 0; k < flight.samples(); ++k) {
    SwarmDensitySample s;
    s.t = flight.planes.front().t[k];
    corners.clear();
    double speed_squared = 0.0;
    for (const PlaneTrack& track : flight.planes) {
      const std::vector<Eigen::Vector3d> c = airframe_corners(box, pose_of(track.x[k]));
      corners.insert(corners.end(), c.begin(), c.end());
      speed_squared += track.v_W[k].squaredNorm();
    }
    s.volume = convex_hull_volume(corners);
    s.kinetic_energy = 0.5 * mass * speed_squared;
    // A hull without volume (degenerate boxes or non-finite poses) gives no density.
    if (s.volume > 0.0) {
      s.energy_density = s.kinetic_energy / s.volume;
      s.mass_density = mass * static_cast<double>(flight.planes.size()) / s.volume;
    }
    out.push_back(s);
  }
  return out;
}

double convex_hull_volume(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return 0.0;
  std::vector<coordT> coords;
  coords.reserve(3 * points.size());
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) return 0.0;
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  }
  // qhull reports flat or degenerate input on its error stream: send that to /dev/null.
  const std::unique_ptr<FILE, int (*)(FILE*)> sink(std::fopen("/dev/null", "w"), &std::fclose);
  if (!sink) throw std::runtime_error("convex_hull_volume: cannot open /dev/null");
  const auto state = std::make_unique<qhT>();  // large: on the heap
  qhT* qh = state.get();
  qh_zero(qh, sink.get());
  char flags[] = "qhull FA";  // FA: compute the total area and volume
  const int exitcode = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), qh_False,
                                    flags, nullptr, sink.get());
  double volume = 0.0;
  if (exitcode == qh_ERRnone && qh->hasAreaVolume) volume = qh->totvol;
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  return std::isfinite(volume) && volume > 0.0 ? volume : 0.0;
}

std::vector<Eigen::Vector3d> airframe_corners(const AirframeBox& box, const AirframePose& pose) {
  const Eigen::Vector3d half(0.5 * box.length, 0.5 * box.span, 0.5 * box.height);
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(8);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d sign((i & 1) != 0 ? 1.0 : -1.0, (i & 2) != 0 ? 1.0 : -1.0,
                               (i & 4) != 0 ? 1.0 : -1.0);
    corners.push_back(pose.p_W + pose.r_WB * sign.cwiseProduct(half));
  }
  return corners;
}

double box_energy_density(int agents, double mass, double speed, const Eigen::Vector3d& dims) {
  if (agents < 0) throw std::invalid_argument("box_energy_density: agents must be >= 0");
  if (!(mass >= 0.0)) throw std::invalid_argument("box_energy_density: mass must be >= 0");
  if (!std::isfinite(speed)) throw std::invalid_argument("box_energy_density: speed not finite");
  if (!(dims.minCoeff() > 0.0) || !dims.allFinite()) {
    throw std::invalid_argument("box_energy_density: dims must be finite and > 0");
  }
  return static_cast<double>(agents) * mass * speed * speed / (2.0 * dims.prod());
}

namespace {

template <class Field>
SeriesStats series_stats(const std::vector<SwarmDensitySample>& samples, Field field) {
  SeriesStats stats;
  if (samples.empty()) return stats;
  std::vector<double> t, value;
  t.reserve(samples.size());
  value.reserve(samples.size());
  stats.max = -kInf;
  for (const SwarmDensitySample& s : samples) {
    t.push_back(s.t);
    value.push_back(s.*field);
    stats.max = std::max(stats.max, s.*field);
  }
  stats.mean = time_mean(t, value);
  return stats;
}

}  // namespace

SeriesStats energy_density_stats(const std::vector<SwarmDensitySample>& samples) {
  return series_stats(samples, &SwarmDensitySample::energy_density);
}

SeriesStats mass_density_stats(const std::vector<SwarmDensitySample>& samples) {
  return series_stats(samples, &SwarmDensitySample::mass_density);
}

}  // namespace wingswarm::core::metrics
