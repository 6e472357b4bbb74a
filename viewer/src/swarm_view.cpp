#include "wingswarm/viewer/swarm_view.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

namespace wingswarm::viewer {

using nlohmann::json;

ClosestPair closest_pair(const std::vector<PlaneView>& planes) {
  ClosestPair best;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    if (!planes[i].has_state) continue;
    for (std::size_t j = i + 1; j < planes.size(); ++j) {
      if (!planes[j].has_state) continue;
      const double d = (planes[i].p_W - planes[j].p_W).norm();
      if (best.a == 0 || d < best.distance) {
        best.a = std::min(planes[i].id, planes[j].id);
        best.b = std::max(planes[i].id, planes[j].id);
        best.distance = d;
      }
    }
  }
  return best;
}

std::vector<Eigen::Vector3d> sample_plan(const core::SharedPlan& plan, int per_knot) {
  std::vector<Eigen::Vector3d> out;
  const auto& k = plan.knots;
  if (k.empty()) return out;
  for (std::size_t i = 0; i + 1 < k.size(); ++i) {
    const double dt = k[i + 1].t - k[i].t;
    for (int j = 0; j < per_knot; ++j) {
      const double s = static_cast<double>(j) / per_knot;
      // Cubic Hermite basis: the same interpolant the peers' obstacle maps use.
      const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
      const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
      out.push_back(h00 * k[i].p_W + h10 * dt * k[i].v_W + h01 * k[i + 1].p_W +
                    h11 * dt * k[i + 1].v_W);
    }
  }
  out.push_back(k.back().p_W);
  return out;
}

void Trail::add(double t, const Eigen::Vector3d& p_W) {
  if (!points_.empty() && t < points_.back().first) points_.clear();
  // The newest position always ends the trail (it meets the plane); older ones are kept one per
  // spacing, so that the trail has at most seconds / spacing + 2 points.
  if (points_.size() >= 2 && t - points_[points_.size() - 2].first < spacing_) {
    points_.back() = {t, p_W};
  } else {
    points_.emplace_back(t, p_W);
  }
  while (!points_.empty() && points_.front().first < t - seconds_) points_.pop_front();
}

std::vector<Eigen::Vector3d> Trail::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(points_.size());
  for (const auto& [t, p] : points_) out.push_back(p);
  return out;
}

LiveSwarm::LiveSwarm(LiveSettings settings) : settings_(settings) {
  for (int i = 1; i <= settings_.planes; ++i) agent(static_cast<core::AgentId>(i));
}

LiveSwarm::Agent* LiveSwarm::agent(core::AgentId id) {
  if (id == 0 || id > settings_.max_agent_id) {
    ++dropped_;
    return nullptr;
  }
  auto it = agents_.find(id);
  if (it == agents_.end()) {
    it = agents_
             .emplace(id, Agent{{},
                                Trail(settings_.trail_seconds, settings_.trail_spacing),
                                {},
                                0,
                                {},
                                {},
                                0.0,
                                0.0,
                                {}})
             .first;
  }
  return &it->second;
}

void LiveSwarm::on_state(const core::MeasuredState& state) {
  if (!state.p_W.allFinite() || !state.euler_zyx.allFinite() || !std::isfinite(state.stamp)) {
    ++dropped_;
    return;
  }
  Agent* a = agent(state.agent_id);
  if (a == nullptr) return;
  // An older sample (reordered datagram) would move the plane back: keep the newest.
  if (a->state && state.stamp < a->state->stamp) return;
  a->state = state;
  a->trail.add(state.stamp, state.p_W);
  newest_ = std::max(newest_, state.stamp);
}

void LiveSwarm::on_plan(const core::SharedPlan& plan) {
  Agent* a = agent(plan.agent_id);
  if (a == nullptr) return;
  if (plan.knots.size() < 2) {
    ++dropped_;
    return;
  }
  for (const core::PlanKnot& k : plan.knots) {
    if (!k.p_W.allFinite() || !k.v_W.allFinite() || !std::isfinite(k.t)) {
      ++dropped_;
      return;
    }
  }
  // A copy of the plan shown (real-time agents send each plan twice) changes nothing.
  if (a->plan && a->plan->sequence == plan.sequence && a->plan->stamp == plan.stamp) return;
  a->plan = plan;
  a->plan_id = ++plans_seen_;
  a->plan_path = sample_plan(plan);
}

void LiveSwarm::on_status(core::AgentId id, const AgentStatus& status, double stamp, double now) {
  Agent* a = agent(id);
  if (a == nullptr) return;
  a->status = status;
  a->status_stamp = stamp;
  a->status_received = now;
}

void LiveSwarm::on_rc_link(core::AgentId id, const RcLinkView& link, double now) {
  Agent* a = agent(id);
  if (a == nullptr) return;
  a->rc = link;
  a->rc_received = now;
}

void LiveSwarm::on_clock(double t) { clock_ = std::max(clock_, t); }

Frame LiveSwarm::frame(double now) const {
  Frame f;
  f.t = clock_ >= 0.0    ? clock_
        : newest_ >= 0.0 ? newest_
                         : std::numeric_limits<double>::quiet_NaN();
  for (const auto& [id, a] : agents_) {
    PlaneView v;
    v.id = id;
    if (a.state) {
      v.has_state = true;
      v.stamp = a.state->stamp;
      v.p_W = a.state->p_W;
      v.euler_zyx = a.state->euler_zyx;
      v.trail = a.trail.points();
    }
    if (a.plan) {
      v.plan_id = a.plan_id;
      v.plan = a.plan_path;
      v.tube_radius = a.plan->tube_radius;
    }
    v.status = a.status;
    if (a.status) v.status_age = now - a.status_received;
    v.silent = !a.status || v.status_age > settings_.silent_after;
    v.rc = a.rc;
    if (v.rc) v.rc->age = now - a.rc_received;
    f.planes.push_back(std::move(v));
  }
  f.closest = closest_pair(f.planes);
  return f;
}

namespace {

// JSON has no NaN or infinity: those become null, which the page shows as "-".
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Positions with millimetres: the page needs no more, and frames stay small.
json point(const Eigen::Vector3d& p) {
  const auto mm = [](double v) { return std::isfinite(v) ? std::round(v * 1000.0) / 1000.0 : 0.0; };
  return json::array({mm(p.x()), mm(p.y()), mm(p.z())});
}

json points(const std::vector<Eigen::Vector3d>& ps) {
  json a = json::array();
  for (const auto& p : ps) a.push_back(point(p));
  return a;
}

json status_json(const AgentStatus& s) {
  json peers = json::array();
  for (const PeerLinkView& p : s.peers) {
    peers.push_back({{"id", p.peer},
                     {"plan_age", number(p.plan_age)},
                     {"loss", number(p.loss)},
                     {"plan_loss", number(p.plan_loss)}});
  }
  return {{"mode", mode_name(s.mode)},
          {"state_quality", state_quality_name(s.state_quality)},
          {"solve_time", number(s.solve_time)},
          {"iterations", s.iterations},
          {"solver_result", s.solver_result},
          {"attempt", attempt_name(s.attempt)},
          {"plan_age", s.plan_age >= 0.0 ? number(s.plan_age) : json(nullptr)},
          {"solves", s.solves},
          {"deadline_misses", s.deadline_misses},
          {"samples_rejected", s.samples_rejected},
          {"failsafe_cycles", s.failsafe_cycles},
          {"peers_seen", s.peers_seen},
          {"min_separation", s.min_separation >= 0.0 ? number(s.min_separation) : json(nullptr)},
          {"peers", peers}};
}

}  // namespace

std::string scene_json(const Scene& s) {
  const json j = {{"source", s.source},
                  {"title", s.title},
                  {"geofence",
                   {{"center", {s.geofence.center.x(), s.geofence.center.y()}},
                    {"size_x", s.geofence.size_x},
                    {"size_y", s.geofence.size_y},
                    {"z_min", s.geofence.z_min},
                    {"z_max", s.geofence.z_max}}},
                  {"planes", s.planes},
                  {"tube_radius", s.tube_radius},
                  {"airframe", {s.airframe.x(), s.airframe.y(), s.airframe.z()}},
                  {"silent_after", s.silent_after}};
  return j.dump();
}

std::string frame_json(const Frame& f) {
  json planes = json::array();
  for (const PlaneView& p : f.planes) {
    json v = {{"id", p.id}, {"has_state", p.has_state}, {"silent", p.silent}};
    if (p.has_state) {
      v["stamp"] = number(p.stamp);
      v["p"] = point(p.p_W);
      v["euler"] = {number(p.euler_zyx.x()), number(p.euler_zyx.y()), number(p.euler_zyx.z())};
      v["trail"] = points(p.trail);
    }
    v["plan_id"] = p.plan_id;
    if (p.plan_id != 0) {
      v["plan"] = points(p.plan);
      v["tube"] = number(p.tube_radius);
    }
    v["status"] = p.status ? status_json(*p.status) : json(nullptr);
    v["status_age"] = p.status_age >= 0.0 ? number(p.status_age) : json(nullptr);
    if (p.rc) {
      v["rc"] = {{"state", rc_link_name(p.rc->link_state)},
                 {"round_trip_time", number(p.rc->round_trip_time)},
                 {"last_ack_age", number(p.rc->last_ack_age)},
                 {"frames_sent", p.rc->frames_sent},
                 {"age", number(p.rc->age)},
                 {"frames_acknowledged", p.rc->frames_acknowledged}};
    } else {
      v["rc"] = nullptr;
    }
    planes.push_back(std::move(v));
  }
  json j = {{"t", number(f.t)}, {"planes", planes}};
  if (f.closest.a != 0) {
    j["closest"] = {{"a", f.closest.a}, {"b", f.closest.b}, {"distance", f.closest.distance}};
  } else {
    j["closest"] = nullptr;
  }
  if (f.replay) {
    j["replay"] = {{"t_begin", f.replay->t_begin},
                   {"t_end", f.replay->t_end},
                   {"speed", f.replay->speed},
                   {"paused", f.replay->paused}};
  }
  return j.dump();
}

namespace {

// The name of a code from its table (index = code); "unknown" outside it.
template <std::size_t N>
const char* name_in(const std::array<const char*, N>& names, int code) {
  return code >= 0 && static_cast<std::size_t>(code) < N ? names[static_cast<std::size_t>(code)]
                                                         : "unknown";
}

}  // namespace

const char* mode_name(int mode) {
  static constexpr std::array<const char*, 4> kNames = {"passive", "active", "fallback",
                                                        "failsafe"};
  return name_in(kNames, mode);
}

const char* attempt_name(int attempt) {
  static constexpr std::array<const char*, 5> kNames = {"none", "warm", "relaxed", "cold", "first"};
  return name_in(kNames, attempt);
}

const char* state_quality_name(int quality) {
  static constexpr std::array<const char*, 5> kNames = {"valid", "tracking lost", "rejected jump",
                                                        "stale", "first frame"};
  return name_in(kNames, quality);
}

const char* rc_link_name(int state) {
  static constexpr std::array<const char*, 4> kNames = {"disarmed", "armed", "hold", "failsafe"};
  return name_in(kNames, state);
}

}  // namespace wingswarm::viewer
