#include "wingswarm/viewer/replay.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>

#include "csv_table.hpp"

namespace wingswarm::viewer {
namespace fs = std::filesystem;
using analysis::CsvTable;
using analysis::read_csv;

namespace {

// Index of the last element <= t of a sorted vector; -1 if none.
std::ptrdiff_t last_at_or_before(const std::vector<double>& ts, double t) {
  return (std::upper_bound(ts.begin(), ts.end(), t) - ts.begin()) - 1;
}

template <class T, class Key>
std::ptrdiff_t last_at_or_before(const std::vector<T>& v, double t, Key key) {
  const auto it =
      std::upper_bound(v.begin(), v.end(), t, [&](double x, const T& e) { return x < key(e); });
  return (it - v.begin()) - 1;
}

}  // namespace

ReplaySwarm::ReplaySwarm(const std::string& dir, const ReplaySettings& settings)
    : settings_(settings) {
  analysis::ReadOptions options;
  options.aircraft_override = settings.aircraft_override;
  const analysis::RunFolder run = analysis::read_run_folder(dir, options);
  scene_.source = "replay";
  scene_.title = run.name;
  scene_.geofence = run.config.geofence;
  scene_.planes = static_cast<int>(run.flight.planes.size());
  scene_.tube_radius = run.config.tube_radius;
  scene_.airframe = {run.aircraft.length, run.aircraft.span, run.aircraft.height};
  scene_.silent_after = settings.silent_after;
  interval_ = run.config.replan_interval;

  std::map<core::AgentId, std::size_t> index;
  for (const core::metrics::PlaneTrack& track : run.flight.planes) {
    PlaneTrack p;
    p.id = track.plane;
    p.t = track.t;
    for (const core::StateVector& x : track.x) {
      p.p_W.emplace_back(x(0), x(1), x(2));
      p.euler_zyx.emplace_back(x(3), x(4), x(5));
    }
    index[p.id] = planes_.size();
    planes_.push_back(std::move(p));
  }
  t_begin_ = planes_.front().t.front();
  t_end_ = planes_.front().t.back();
  for (const core::metrics::PlanRecord& r : run.plans) {
    const auto it = index.find(r.plane);
    if (it == index.end() || r.plan.empty()) continue;  // a plan of a plane without truth
    const core::SharedPlan shared =
        r.plan.to_shared_plan(r.plane, r.sequence, r.plan.start_time(), scene_.tube_radius);
    planes_[it->second].plans.push_back({r.plan.start_time(), sample_plan(shared)});
  }
  std::size_t base = 0;
  for (PlaneTrack& p : planes_) {
    std::stable_sort(p.plans.begin(), p.plans.end(),
                     [](const Plan& a, const Plan& b) { return a.t0 < b.t0; });
    plan_base_.push_back(base);
    base += p.plans.size();
  }
  if (fs::is_regular_file(fs::path(dir) / "status.csv")) {
    read_status_table(dir);
    if (fs::is_regular_file(fs::path(dir) / "peer_links.csv")) read_peer_links(dir);
  } else {
    derive_statuses(dir);
  }
}

void ReplaySwarm::read_status_table(const std::string& dir) {
  has_status_table_ = true;
  static const std::vector<std::string> kColumns = {"t",
                                                    "plane",
                                                    "mode",
                                                    "state_quality",
                                                    "solve_time",
                                                    "iterations",
                                                    "solver_result",
                                                    "attempt",
                                                    "plan_age",
                                                    "solves",
                                                    "deadline_misses",
                                                    "samples_rejected",
                                                    "failsafe_cycles",
                                                    "peers_seen",
                                                    "min_separation"};
  const CsvTable s =
      read_csv((fs::path(dir) / "status.csv").string(), {kColumns, {"t", "plane", "mode"}});
  std::map<core::AgentId, std::size_t> index;
  for (std::size_t i = 0; i < planes_.size(); ++i) index[planes_[i].id] = i;
  const auto& col = [&](const char* name) -> const std::vector<double>& { return s.column(name); };
  const auto count = [](double v) {
    return std::isfinite(v) && v >= 0.0 ? static_cast<std::uint64_t>(v) : std::uint64_t{0};
  };
  for (std::size_t r = 0; r < s.rows(); ++r) {
    const auto it = index.find(static_cast<core::AgentId>(col("plane")[r]));
    if (it == index.end()) s.fail(r, "plane", "not a plane of truth.csv");
    TimedStatus ts;
    ts.t = col("t")[r];
    AgentStatus& a = ts.status;
    a.mode = static_cast<int>(col("mode")[r]);
    a.state_quality = static_cast<int>(count(col("state_quality")[r]));
    a.solve_time = col("solve_time")[r];
    a.iterations = static_cast<std::uint32_t>(count(col("iterations")[r]));
    a.solver_result = static_cast<int>(count(col("solver_result")[r]));
    a.attempt = static_cast<int>(count(col("attempt")[r]));
    a.plan_age = col("plan_age")[r];
    a.solves = count(col("solves")[r]);
    a.deadline_misses = count(col("deadline_misses")[r]);
    a.samples_rejected = count(col("samples_rejected")[r]);
    a.failsafe_cycles = count(col("failsafe_cycles")[r]);
    a.peers_seen = static_cast<std::uint32_t>(count(col("peers_seen")[r]));
    a.min_separation = col("min_separation")[r];
    std::vector<TimedStatus>& v = planes_[it->second].statuses;
    // The world keeps only a plane's newest status; equal stamps keep the later row.
    if (!v.empty() && ts.t < v.back().t) s.fail(r, "t", "time goes back for this plane");
    v.push_back(std::move(ts));
  }
}

void ReplaySwarm::read_peer_links(const std::string& dir) {
  const CsvTable l = read_csv((fs::path(dir) / "peer_links.csv").string(),
                              {{"t", "plane", "peer", "plan_age", "loss", "plans", "plans_missed"},
                               {"t", "plane", "peer"}});
  std::map<core::AgentId, std::size_t> index;
  for (std::size_t i = 0; i < planes_.size(); ++i) index[planes_[i].id] = i;
  // Each agent writes all its peers at once every 0.1 s: the rows of one (plane, t) are one
  // status's peers; they go to that plane's newest status at or before t.
  for (std::size_t r = 0; r < l.rows(); ++r) {
    const auto it = index.find(static_cast<core::AgentId>(l.column("plane")[r]));
    if (it == index.end()) l.fail(r, "plane", "not a plane of truth.csv");
    std::vector<TimedStatus>& v = planes_[it->second].statuses;
    const std::ptrdiff_t k =
        last_at_or_before(v, l.column("t")[r], [](const TimedStatus& s) { return s.t; });
    if (k < 0) continue;
    PeerLinkView p;
    p.peer = static_cast<core::AgentId>(l.column("peer")[r]);
    p.plan_age = l.column("plan_age")[r];
    p.loss = l.column("loss")[r];
    const double plans = l.column("plans")[r], missed = l.column("plans_missed")[r];
    p.plan_loss = plans + missed > 0.0 ? missed / (plans + missed) : 0.0;
    auto& peers = v[static_cast<std::size_t>(k)].status.peers;
    const auto same = std::find_if(peers.begin(), peers.end(),
                                   [&](const PeerLinkView& q) { return q.peer == p.peer; });
    if (same != peers.end())
      *same = p;
    else
      peers.push_back(p);
  }
  // A status between two peer-link rows shows the links last written before it.
  for (PlaneTrack& plane : planes_) {
    for (std::size_t i = 1; i < plane.statuses.size(); ++i) {
      if (plane.statuses[i].status.peers.empty()) {
        plane.statuses[i].status.peers = plane.statuses[i - 1].status.peers;
      }
    }
  }
}

void ReplaySwarm::derive_statuses(const std::string& dir) {
  // A one-process run has no status topic: what an agent's status would have said comes from its
  // command of each control cycle (mode) and its planning intervals (plans.csv).
  const CsvTable c =
      read_csv((fs::path(dir) / "commands.csv").string(), {{}, {"t", "plane", "mode"}});
  const CsvTable p = read_csv((fs::path(dir) / "plans.csv").string(),
                              {{"t_request", "plane", "t0", "status", "usable", "iterations_all",
                                "solve_wall_time", "overrun", "sequence", "attempt"},
                               {"t_request", "plane", "t0"}});
  std::map<core::AgentId, std::size_t> index;
  for (std::size_t i = 0; i < planes_.size(); ++i) index[planes_[i].id] = i;
  std::vector<std::vector<std::size_t>> plan_rows(planes_.size());
  for (std::size_t r = 0; r < p.rows(); ++r) {
    const auto it = index.find(static_cast<core::AgentId>(p.column("plane")[r]));
    if (it != index.end()) plan_rows[it->second].push_back(r);
  }
  std::vector<std::size_t> next(planes_.size(), 0);
  std::vector<AgentStatus> current(planes_.size());
  // Accepted plans not yet flown (their t0 lies ahead), and the start of the one being tracked.
  std::vector<std::vector<double>> upcoming(planes_.size());
  std::vector<double> tracked_t0(planes_.size(), -1.0);
  for (std::size_t r = 0; r < c.rows(); ++r) {
    const auto it = index.find(static_cast<core::AgentId>(c.column("plane")[r]));
    if (it == index.end()) c.fail(r, "plane", "not a plane of truth.csv");
    const std::size_t i = it->second;
    const double t = c.column("t")[r];
    AgentStatus& a = current[i];
    while (next[i] < plan_rows[i].size() && p.column("t_request")[plan_rows[i][next[i]]] <= t) {
      const std::size_t q = plan_rows[i][next[i]++];
      ++a.solves;
      a.solve_time = p.column("solve_wall_time")[q];
      a.iterations = static_cast<std::uint32_t>(std::max(0.0, p.column("iterations_all")[q]));
      a.solver_result = static_cast<int>(p.column("status")[q]);
      a.attempt = static_cast<int>(p.column("attempt")[q]);
      // Overruns stand for deadline misses: in virtual time no result is ever late.
      if (p.column("overrun")[q] != 0.0) ++a.deadline_misses;
      if (p.column("sequence")[q] > 0.0) upcoming[i].push_back(p.column("t0")[q]);
    }
    for (auto u = upcoming[i].begin(); u != upcoming[i].end();) {
      if (*u <= t + 1e-9) {
        tracked_t0[i] = std::max(tracked_t0[i], *u);
        u = upcoming[i].erase(u);
      } else {
        ++u;
      }
    }
    a.mode = static_cast<int>(c.column("mode")[r]);
    a.plan_age = tracked_t0[i] >= 0.0 ? t - tracked_t0[i] : -1.0;
    planes_[i].statuses.push_back({t, a});
  }
}

Frame ReplaySwarm::frame(double t) const {
  Frame f;
  t = std::clamp(t, t_begin_, t_end_);
  f.t = t;
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    const PlaneTrack& track = planes_[i];
    PlaneView v;
    v.id = track.id;
    const std::ptrdiff_t k = last_at_or_before(track.t, t);
    if (k >= 0) {
      const auto ku = static_cast<std::size_t>(k);
      v.has_state = true;
      v.stamp = track.t[ku];
      v.p_W = track.p_W[ku];
      v.euler_zyx = track.euler_zyx[ku];
      // The trail: every n-th truth sample back to trail_seconds, ending at the plane.
      const double dt = track.t.size() > 1 ? (t_end_ - t_begin_) / (track.t.size() - 1) : 1.0;
      const auto step = static_cast<std::ptrdiff_t>(
          std::max(1.0, std::round(settings_.trail_spacing / std::max(dt, 1e-6))));
      std::vector<Eigen::Vector3d> trail;
      for (std::ptrdiff_t j = k;
           j >= 0 && track.t[static_cast<std::size_t>(j)] >= t - settings_.trail_seconds;
           j -= step) {
        trail.push_back(track.p_W[static_cast<std::size_t>(j)]);
      }
      std::reverse(trail.begin(), trail.end());
      v.trail = std::move(trail);
    }
    const std::ptrdiff_t pk = last_at_or_before(track.plans, t, [](const Plan& p) { return p.t0; });
    if (pk >= 0) {
      v.plan_id = plan_base_[i] + static_cast<std::size_t>(pk) + 1;
      v.plan = track.plans[static_cast<std::size_t>(pk)].path;
      v.tube_radius = scene_.tube_radius;
    }
    const std::ptrdiff_t sk =
        last_at_or_before(track.statuses, t, [](const TimedStatus& s) { return s.t; });
    if (sk >= 0) {
      const TimedStatus& s = track.statuses[static_cast<std::size_t>(sk)];
      v.status = s.status;
      v.status_age = t - s.t;
    }
    v.silent = !v.status || v.status_age > settings_.silent_after;
    f.planes.push_back(std::move(v));
  }
  f.closest = closest_pair(f.planes);
  return f;
}

ReplayClock::ReplayClock(double t_begin, double t_end, double speed, bool paused, double now)
    : t_begin_(t_begin),
      t_end_(t_end),
      speed_(1.0),
      paused_(paused),
      anchor_t_(t_begin),
      anchor_now_(now) {
  set_speed(speed, now);
}

double ReplayClock::time(double now) const {
  if (paused_) return anchor_t_;
  return std::clamp(anchor_t_ + (now - anchor_now_) * speed_, t_begin_, t_end_);
}

ReplayPosition ReplayClock::position(double now) const {
  // At the end the replay stands still, shown as paused, so that play starts it again.
  const bool at_end = time(now) >= t_end_;
  return {t_begin_, t_end_, speed_, paused_ || at_end};
}

void ReplayClock::set_speed(double speed, double now) {
  if (!(speed > 0.0 && speed <= 100.0)) {
    throw std::invalid_argument("replay speed must be in (0, 100], not " + std::to_string(speed));
  }
  anchor_t_ = time(now);
  anchor_now_ = now;
  speed_ = speed;
}

void ReplayClock::set_paused(bool paused, double now) {
  anchor_t_ = time(now);
  anchor_now_ = now;
  // Play at the end starts again from the beginning.
  if (!paused && anchor_t_ >= t_end_) anchor_t_ = t_begin_;
  paused_ = paused;
}

void ReplayClock::seek(double t, double now) {
  anchor_t_ = std::isfinite(t) ? std::clamp(t, t_begin_, t_end_) : anchor_t_;
  anchor_now_ = now;
}

}  // namespace wingswarm::viewer
