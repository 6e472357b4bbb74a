#include "wingswarm/core/trajectory_obstacle_map.hpp"

#include <algorithm>

#include <cmath>
#include <limits>

#include "wingswarm/core/trajectory.hpp"

namespace wingswarm::core {

const char* to_string(PlanRejection r) {
  switch (r) {
    case PlanRejection::kAccepted: return "accepted";
    case PlanRejection::kOwnPlan: return "own plan";
    case PlanRejection::kTooFewKnots: return "too few knots";
    case PlanRejection::kTooManyKnots: return "too many knots";
    case PlanRejection::kNonFinite: return "non-finite number";
    case PlanRejection::kNonIncreasingTimes: return "knot times not strictly increasing from 0";
    case PlanRejection::kImplausible: return "implausible speed, position or tube radius";
    case PlanRejection::kOutOfOrder: return "older than the stored plan";
    case PlanRejection::kCount: break;
  }
  return "unknown";
}

TrajectoryObstacleMap::TrajectoryObstacleMap(AgentId self, ObstacleMapSettings settings)
    : self_(self), settings_(settings) {}

PlanRejection TrajectoryObstacleMap::check(const SharedPlan& plan) const {
  if (plan.agent_id == self_) return PlanRejection::kOwnPlan;
  if (plan.knots.size() < 2) return PlanRejection::kTooFewKnots;
  if (plan.knots.size() > kMaxPlanKnots) return PlanRejection::kTooManyKnots;
  if (!std::isfinite(plan.start) || !std::isfinite(plan.stamp) ||
      !std::isfinite(plan.tube_radius)) {
    return PlanRejection::kNonFinite;
  }
  for (const PlanKnot& k : plan.knots) {
    if (!std::isfinite(k.t) || !k.p_W.allFinite() || !k.v_W.allFinite() ||
        !k.euler_zyx.allFinite()) {
      return PlanRejection::kNonFinite;
    }
  }
  if (plan.knots.front().t != 0.0) return PlanRejection::kNonIncreasingTimes;
  for (std::size_t i = 1; i < plan.knots.size(); ++i) {
    if (!(plan.knots[i].t > plan.knots[i - 1].t)) return PlanRejection::kNonIncreasingTimes;
  }
  if (plan.knots.back().t > settings_.max_duration || plan.tube_radius < 0.0 ||
      plan.tube_radius > 10.0) {
    return PlanRejection::kImplausible;
  }
  for (const PlanKnot& k : plan.knots) {
    if (k.v_W.norm() > settings_.max_speed ||
        k.p_W.cwiseAbs().maxCoeff() > settings_.max_abs_position) {
      return PlanRejection::kImplausible;
    }
  }
  if (auto it = plans_.find(plan.agent_id); it != plans_.end()) {
    const SharedPlan& stored = it->second;
    if (plan.start < stored.start ||
        (plan.start == stored.start && plan.sequence <= stored.sequence)) {
      return PlanRejection::kOutOfOrder;
    }
  }
  return PlanRejection::kAccepted;
}

PlanRejection TrajectoryObstacleMap::update(const SharedPlan& plan) {
  const PlanRejection r = check(plan);
  if (r == PlanRejection::kAccepted) {
    plans_[plan.agent_id] = plan;
    ++accepted_;
  } else {
    ++rejected_[static_cast<std::size_t>(r)];
  }
  return r;
}

void TrajectoryObstacleMap::prune(double now) {
  now_ = now;
  for (auto it = plans_.begin(); it != plans_.end();) {
    const double end = it->second.start + it->second.knots.back().t;
    if (now - end > settings_.max_plan_age) {
      it = plans_.erase(it);
    } else {
      ++it;
    }
  }
}

double TrajectoryObstacleMap::margin(AgentId peer) const {
  const auto it = plans_.find(peer);
  if (it == plans_.end()) return 0.0;
  const double tubes = std::max(0.0, own_tube_ - nominal_tube_) +
                       std::max(0.0, it->second.tube_radius - nominal_tube_);
  const double stale = now_ - it->second.stamp - settings_.stale_after;
  if (!(stale > 0.0)) return tubes;
  return tubes + std::min(settings_.stale_growth * stale, settings_.stale_margin_max);
}

void TrajectoryObstacleMap::set_tubes(double nominal, double own) {
  nominal_tube_ = nominal;
  own_tube_ = own;
}

std::vector<AgentId> TrajectoryObstacleMap::peers() const {
  std::vector<AgentId> out;
  out.reserve(plans_.size());
  for (const auto& kv : plans_) out.push_back(kv.first);
  return out;
}

const SharedPlan* TrajectoryObstacleMap::plan(AgentId peer) const {
  auto it = plans_.find(peer);
  return it == plans_.end() ? nullptr : &it->second;
}

std::optional<PeerSample> TrajectoryObstacleMap::sample(AgentId peer, double t) const {
  const SharedPlan* plan_ptr = plan(peer);
  if (plan_ptr == nullptr) return std::nullopt;
  const std::vector<PlanKnot>& k = plan_ptr->knots;
  const double tau = t - plan_ptr->start;
  PeerSample s;
  if (tau < 0.0) {
    s.v_W = k.front().v_W;
    s.p_W = k.front().p_W + tau * s.v_W;
    return s;
  }
  if (tau > k.back().t) {
    s.v_W = k.back().v_W;
    s.p_W = k.back().p_W + (tau - k.back().t) * s.v_W;
    return s;
  }
  std::size_t i = 1;
  while (i + 1 < k.size() && k[i].t < tau) ++i;
  const double h = k[i].t - k[i - 1].t;
  hermite<Eigen::Vector3d>(k[i - 1].p_W, k[i - 1].v_W, k[i].p_W, k[i].v_W, h,
                           (tau - k[i - 1].t) / h, &s.p_W, &s.v_W, &s.a_W);
  return s;
}

double TrajectoryObstacleMap::clearance(const Eigen::Vector3d& p_W, double t) const {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& kv : plans_) {
    best = std::min(best, (sample(kv.first, t)->p_W - p_W).norm());
  }
  return best;
}

double TrajectoryObstacleMap::max_speed(AgentId peer) const {
  const SharedPlan* p = plan(peer);
  double v = 0.0;
  if (p != nullptr) {
    for (const PlanKnot& k : p->knots) v = std::max(v, k.v_W.norm());
  }
  return v;
}

std::uint64_t TrajectoryObstacleMap::rejected_total() const {
  std::uint64_t n = 0;
  for (std::uint64_t r : rejected_) n += r;
  return n;
}

}  // namespace wingswarm::core
