#include "wingswarm/core/trajectory_obstacle_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace wingswarm::core {
namespace {

// A straight plan at constant velocity: n knots every dt from p0.
SharedPlan straight(AgentId id, double start, const Eigen::Vector3d& p0, const Eigen::Vector3d& v,
                    int n = 11, double dt = 0.1) {
  SharedPlan plan;
  plan.agent_id = id;
  plan.start = start;
  plan.stamp = start;
  plan.tube_radius = 0.5;
  for (int k = 0; k < n; ++k) {
    PlanKnot knot;
    knot.t = dt * k;
    knot.p_W = p0 + v * knot.t;
    knot.v_W = v;
    plan.knots.push_back(knot);
  }
  return plan;
}

TEST(TrajectoryObstacleMap, KeepsTheNewestPlanPerPeerAndDropsOlderOnes) {
  TrajectoryObstacleMap map(1);
  EXPECT_EQ(map.update(straight(2, 10.0, {0, 0, 0}, {4, 0, 0})), PlanRejection::kAccepted);
  EXPECT_EQ(map.update(straight(2, 10.2, {0.8, 0, 0}, {4, 0, 0})), PlanRejection::kAccepted);
  EXPECT_EQ(map.update(straight(2, 10.0, {0, 0, 0}, {4, 0, 0})), PlanRejection::kOutOfOrder);
  EXPECT_EQ(map.update(straight(3, 10.0, {0, 5, 0}, {0, -4, 0})), PlanRejection::kAccepted);
  EXPECT_EQ(map.peers().size(), 2u);
  EXPECT_DOUBLE_EQ(map.plan(2)->start, 10.2);
  EXPECT_EQ(map.rejected(PlanRejection::kOutOfOrder), 1u);
}

TEST(TrajectoryObstacleMap, RejectsAndCountsMalformedPlans) {
  TrajectoryObstacleMap map(1);
  SharedPlan nan = straight(2, 0.0, {0, 0, 0}, {4, 0, 0});
  nan.knots[3].p_W.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(map.update(nan), PlanRejection::kNonFinite);
  SharedPlan backwards = straight(2, 0.0, {0, 0, 0}, {4, 0, 0});
  backwards.knots[4].t = backwards.knots[3].t;
  EXPECT_EQ(map.update(backwards), PlanRejection::kNonIncreasingTimes);
  EXPECT_EQ(map.update(straight(2, 0.0, {0, 0, 0}, {4, 0, 0}, 25)), PlanRejection::kTooManyKnots);
  EXPECT_EQ(map.update(straight(2, 0.0, {0, 0, 0}, {4, 0, 0}, 1)), PlanRejection::kTooFewKnots);
  EXPECT_EQ(map.update(straight(1, 0.0, {0, 0, 0}, {4, 0, 0})), PlanRejection::kOwnPlan);
  EXPECT_EQ(map.update(straight(2, 0.0, {0, 0, 0}, {400, 0, 0})), PlanRejection::kImplausible);
  SharedPlan inf_start = straight(2, 0.0, {0, 0, 0}, {4, 0, 0});
  inf_start.start = std::numeric_limits<double>::infinity();
  EXPECT_EQ(map.update(inf_start), PlanRejection::kNonFinite);
  EXPECT_EQ(map.rejected_total(), 7u);
  EXPECT_EQ(map.accepted(), 0u);
  EXPECT_TRUE(map.peers().empty());
}

TEST(TrajectoryObstacleMap, SamplesThePeersHermiteCurveAndExtrapolatesStraight) {
  TrajectoryObstacleMap map(1);
  // A knot set from a circle of radius 2 at 2 rad/s: the Hermite curve stays close to it.
  SharedPlan plan;
  plan.agent_id = 4;
  plan.start = 5.0;
  for (int k = 0; k <= 10; ++k) {
    const double t = 0.1 * k;
    PlanKnot knot;
    knot.t = t;
    knot.p_W = {2 * std::cos(2 * t), 2 * std::sin(2 * t), 1.0};
    knot.v_W = {-4 * std::sin(2 * t), 4 * std::cos(2 * t), 0.0};
    plan.knots.push_back(knot);
  }
  ASSERT_EQ(map.update(plan), PlanRejection::kAccepted);
  for (double t = 5.0; t <= 6.0; t += 0.013) {
    const PeerSample s = *map.sample(4, t);
    const double tau = t - 5.0;
    EXPECT_NEAR(s.p_W.x(), 2 * std::cos(2 * tau), 2e-4);
    EXPECT_NEAR(s.p_W.y(), 2 * std::sin(2 * tau), 2e-4);
    EXPECT_NEAR(s.v_W.norm(), 4.0, 0.01);
    EXPECT_NEAR(s.a_W.norm(), 8.0, 0.3);  // centripetal
  }
  const PeerSample after = *map.sample(4, 6.5);
  EXPECT_LT((after.p_W - (plan.knots.back().p_W + 0.5 * plan.knots.back().v_W)).norm(), 1e-12);
  EXPECT_FALSE(map.sample(9, 5.0).has_value());
  EXPECT_NEAR(map.clearance({2, 0, 1}, 5.0), 0.0, 1e-12);
}

TEST(TrajectoryObstacleMap, PrunesPlansThatEndedLongAgo) {
  TrajectoryObstacleMap map(1, ObstacleMapSettings{});
  map.update(straight(2, 0.0, {0, 0, 0}, {4, 0, 0}));
  map.prune(2.0);
  EXPECT_EQ(map.peers().size(), 1u);
  map.prune(3.0);
  EXPECT_TRUE(map.peers().empty());
}

TEST(TrajectoryObstacleMap, ASilentPeersMarginGrowsWithItsPlansAgeUpToTheLimit) {
  ObstacleMapSettings settings;
  TrajectoryObstacleMap map(1, settings);
  map.update(straight(2, 10.0, {0, 0, 0}, {4, 0, 0}));  // published at 10 s
  EXPECT_EQ(map.margin(2), 0.0) << "before any prune: no time to age by";
  map.prune(10.0 + settings.stale_after);
  EXPECT_EQ(map.margin(2), 0.0) << "fresh";
  map.prune(10.0 + settings.stale_after + 0.3);
  EXPECT_NEAR(map.margin(2), settings.stale_growth * 0.3, 1e-12);
  map.prune(10.0 + settings.stale_after + 0.3 + 10.0 * settings.stale_margin_max);
  EXPECT_TRUE(map.peers().empty()) << "pruned long after its plan ended";
  map.update(straight(2, 11.0, {0, 0, 0}, {4, 0, 0}));
  map.prune(12.95);
  EXPECT_EQ(map.margin(2), settings.stale_margin_max);
  map.update(straight(2, 12.95, {0, 0, 0}, {4, 0, 0}));
  EXPECT_EQ(map.margin(2), 0.0) << "a new plan: fresh again";
  EXPECT_EQ(map.margin(3), 0.0) << "an unknown peer";
}

}  // namespace
}  // namespace wingswarm::core
