#pragma once
// Peers' planned trajectories, seen by the planner as moving obstacles (the paper's trajectory
// obstacle map M_tau). Positions in world frame W [m]; times on the swarm clock [s].

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::core {

/// Why a received plan was not stored.
enum class PlanRejection : std::uint8_t {
  kAccepted = 0,
  kOwnPlan,            ///< carries this agent's own id
  kTooFewKnots,        ///< fewer than 2 knots
  kTooManyKnots,       ///< more than kMaxPlanKnots
  kNonFinite,          ///< NaN or infinity anywhere
  kNonIncreasingTimes, ///< knot times not strictly increasing, or the first not 0
  kImplausible,        ///< speeds, positions or tube radius outside physical bounds
  kOutOfOrder,         ///< older than the plan already stored for that peer
  kCount
};
const char* to_string(PlanRejection r);

/// Limits for accepting peers' plans.
struct ObstacleMapSettings {
  double max_plan_age = 1.5;     ///< plans that ended more than this before `now` are dropped [s]
  double max_speed = 25.0;       ///< larger knot speeds are implausible [m/s]
  double max_abs_position = 1e4; ///< [m]
  double max_duration = 10.0;    ///< longest plan accepted [s]
  /// A peer whose newest plan was published longer than stale_after ago (its next plans lost, or
  /// the peer gone) is kept with a separation margin growing at stale_growth up to
  /// stale_margin_max: the longer it is silent, the further it may be from the plan it sent.
  double stale_after = 0.45;       ///< [s] (two lost plans at T = 0.2 s are still fresh)
  double stale_growth = 1.0;       ///< [m/s]
  double stale_margin_max = 1.0;   ///< [m]
};

/// Position, velocity and acceleration of a peer's plan at one time.
struct PeerSample {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();
};

class TrajectoryObstacleMap {
 public:
  TrajectoryObstacleMap(AgentId self, ObstacleMapSettings settings = {});

  /// Keeps the newest plan per peer; drops plans that are malformed or older than the stored one,
  /// and counts them by reason.
  PlanRejection update(const SharedPlan& plan);

  /// Forgets peers whose plans ended more than max_plan_age before `now`; `now` is also the time
  /// the stale margins are taken at.
  void prune(double now);

  /// The extra separation to keep from a peer [m]: the tubes' excess over rho (set_tubes), plus a
  /// margin for its plan's age at the last prune() (0 while fresh); 0 for an unknown peer.
  double margin(AgentId peer) const;
  /// The tubes: `nominal` is rho, which the planner's separation already holds on each side;
  /// the excess of this plane's `own` tube and of each peer's published one over it is added to
  /// the margin. [m]
  void set_tubes(double nominal, double own);

  /// Peers with a stored plan, in id order.
  std::vector<AgentId> peers() const;
  const SharedPlan* plan(AgentId peer) const;

  /// The peer's planned position at swarm time t: the cubic Hermite curve through its knots
  /// (positions and world-frame rates); before the first and after the last knot, straight-line
  /// extrapolation at the end knot's velocity. std::nullopt for an unknown peer.
  std::optional<PeerSample> sample(AgentId peer, double t) const;

  /// Smallest distance from p_W at time t to any stored peer plan (+inf without peers) [m].
  double clearance(const Eigen::Vector3d& p_W, double t) const;

  /// Largest knot speed of a peer's plan [m/s] (0 for an unknown peer).
  double max_speed(AgentId peer) const;

  std::uint64_t accepted() const { return accepted_; }
  std::uint64_t rejected(PlanRejection reason) const {
    return rejected_[static_cast<std::size_t>(reason)];
  }
  std::uint64_t rejected_total() const;

 private:
  PlanRejection check(const SharedPlan& plan) const;
  AgentId self_;
  ObstacleMapSettings settings_;
  std::map<AgentId, SharedPlan> plans_;
  double now_ = -std::numeric_limits<double>::infinity();  // of the last prune() [s]
  // set_tubes() [m]; until it is called no tube counts (+inf: no excess over it).
  double nominal_tube_ = std::numeric_limits<double>::infinity(), own_tube_ = 0.0;
  std::uint64_t accepted_ = 0;
  std::array<std::uint64_t, static_cast<std::size_t>(PlanRejection::kCount)> rejected_{};
};

}  // namespace wingswarm::core
