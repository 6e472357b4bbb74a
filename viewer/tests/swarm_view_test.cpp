// The viewer's model without a network: the live swarm from samples, silence, the trail's
// bound, plan sampling, the closest pair, the replay clock, and the JSON the page reads.

#include "wingswarm/viewer/swarm_view.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "wingswarm/viewer/replay.hpp"

namespace wingswarm::viewer {
namespace {

core::MeasuredState state(core::AgentId id, double t, double x, double y, double z) {
  core::MeasuredState s;
  s.agent_id = id;
  s.stamp = t;
  s.p_W = {x, y, z};
  s.euler_zyx = {0.1, -0.2, 0.3};
  return s;
}

TEST(LiveSwarm, ShowsTheScenariosPlanesBeforeTheirFirstSampleAsSilentWithoutState) {
  LiveSettings settings;
  settings.planes = 3;
  const LiveSwarm swarm(settings);
  const Frame f = swarm.frame(0.0);
  ASSERT_EQ(f.planes.size(), 3u);
  for (const PlaneView& p : f.planes) {
    EXPECT_FALSE(p.has_state);
    EXPECT_TRUE(p.silent);
  }
  EXPECT_EQ(f.closest.a, 0u);
  EXPECT_TRUE(std::isnan(f.t));
}

TEST(LiveSwarm, AnAgentWhoseStatusStopsIsSilentOnceOlderThanTheLimit) {
  LiveSettings settings;
  settings.silent_after = 0.3;
  LiveSwarm swarm(settings);
  AgentStatus s;
  s.mode = 1;
  swarm.on_status(1, s, 10.0, 100.0);
  swarm.on_status(2, s, 10.0, 100.0);
  swarm.on_status(2, s, 10.25, 100.25);
  const Frame before = swarm.frame(100.29);
  EXPECT_FALSE(before.planes[0].silent);
  EXPECT_FALSE(before.planes[1].silent);
  const Frame after = swarm.frame(100.31);
  EXPECT_TRUE(after.planes[0].silent) << "agent 1's status is 0.31 s old";
  EXPECT_FALSE(after.planes[1].silent) << "agent 2's status is 0.06 s old";
  EXPECT_NEAR(after.planes[0].status_age, 0.31, 1e-9);
  ASSERT_TRUE(after.planes[0].status.has_value());
  EXPECT_EQ(after.planes[0].status->mode, 1);
}

TEST(LiveSwarm, KeepsTheNewestStateAndFindsTheClosestPair) {
  LiveSwarm swarm(LiveSettings{});
  swarm.on_state(state(1, 1.0, 0, 0, 2));
  swarm.on_state(state(2, 1.0, 3, 0, 2));
  swarm.on_state(state(3, 1.0, 0, 1.5, 2));
  swarm.on_state(state(3, 0.5, 9, 9, 9));  // older: a reordered datagram
  const Frame f = swarm.frame(0.0);
  ASSERT_EQ(f.planes.size(), 3u);
  EXPECT_DOUBLE_EQ(f.planes[2].p_W.x(), 0.0);
  EXPECT_EQ(f.closest.a, 1u);
  EXPECT_EQ(f.closest.b, 3u);
  EXPECT_DOUBLE_EQ(f.closest.distance, 1.5);
  EXPECT_DOUBLE_EQ(f.t, 1.0);
}

TEST(LiveSwarm, DropsIdsOutsideTheBoundAndNonFiniteStates) {
  LiveSettings settings;
  settings.max_agent_id = 8;
  LiveSwarm swarm(settings);
  swarm.on_state(state(9, 1.0, 0, 0, 2));
  swarm.on_state(state(0, 1.0, 0, 0, 2));
  swarm.on_state(state(1, 1.0, std::nan(""), 0, 2));
  EXPECT_EQ(swarm.frame(0.0).planes.size(), 0u);
  EXPECT_EQ(swarm.dropped(), 3u);
}

TEST(LiveSwarm, ACopyOfThePlanShownKeepsItsIdAndANewPlanChangesIt) {
  LiveSwarm swarm(LiveSettings{});
  core::SharedPlan plan;
  plan.agent_id = 1;
  plan.sequence = 4;
  plan.stamp = 2.0;
  plan.tube_radius = 0.35;
  plan.knots = {{0.0, {0, 0, 2}, {5, 0, 0}, Eigen::Vector3d::Zero()},
                {0.2, {1, 0, 2}, {5, 0, 0}, Eigen::Vector3d::Zero()}};
  swarm.on_plan(plan);
  const std::uint64_t first = swarm.frame(0).planes[0].plan_id;
  swarm.on_plan(plan);
  EXPECT_EQ(swarm.frame(0).planes[0].plan_id, first);
  plan.sequence = 5;
  swarm.on_plan(plan);
  EXPECT_NE(swarm.frame(0).planes[0].plan_id, first);
  EXPECT_DOUBLE_EQ(swarm.frame(0).planes[0].tube_radius, 0.35);
}

TEST(Trail, StaysBoundedWhateverTheSampleRate) {
  Trail trail(3.0, 0.1);
  for (int i = 0; i <= 10000; ++i) trail.add(i * 0.001, Eigen::Vector3d(i * 0.001, 0, 0));
  const auto points = trail.points();
  EXPECT_LE(points.size(), 32u);
  EXPECT_GE(points.size(), 29u);
  EXPECT_DOUBLE_EQ(points.back().x(), 10.0) << "the trail ends at the plane";
  EXPECT_GE(points.front().x(), 7.0 - 1e-9);
}

TEST(SamplePlan, FollowsTheHermiteCubicThroughKnotsAndRates) {
  // x(t) = t^3 on [0, 1]: knots at 0 and 1 with rates 0 and 3 give it exactly.
  core::SharedPlan plan;
  plan.knots = {{0.0, {0, 0, 0}, {0, 0, 0}, Eigen::Vector3d::Zero()},
                {1.0, {1, 0, 0}, {3, 0, 0}, Eigen::Vector3d::Zero()}};
  const auto points = sample_plan(plan, 4);
  ASSERT_EQ(points.size(), 5u);
  for (int j = 0; j < 5; ++j) {
    const double s = j / 4.0;
    EXPECT_NEAR(points[static_cast<std::size_t>(j)].x(), s * s * s, 1e-12);
  }
}

TEST(ReplayClock, PlaysAtItsSpeedPausesSeeksAndStopsAtTheEnd) {
  ReplayClock clock(0.0, 10.0, 2.0, false, 100.0);
  EXPECT_DOUBLE_EQ(clock.time(101.0), 2.0);
  clock.set_paused(true, 101.0);
  EXPECT_DOUBLE_EQ(clock.time(105.0), 2.0);
  clock.seek(7.5, 105.0);
  EXPECT_DOUBLE_EQ(clock.time(106.0), 7.5);
  clock.set_paused(false, 106.0);
  EXPECT_DOUBLE_EQ(clock.time(107.0), 9.5);
  EXPECT_DOUBLE_EQ(clock.time(200.0), 10.0);
  EXPECT_TRUE(clock.position(200.0).paused) << "at the end the replay shows as paused";
  clock.set_paused(false, 200.0);
  EXPECT_DOUBLE_EQ(clock.time(200.0), 0.0) << "play at the end starts again";
  EXPECT_THROW(clock.set_speed(0.0, 200.0), std::invalid_argument);
  EXPECT_THROW(clock.set_speed(1000.0, 200.0), std::invalid_argument);
}

TEST(FrameJson, WritesNonFiniteNumbersAsNullAndNamesTheModes) {
  Frame f;
  f.t = std::nan("");
  PlaneView p;
  p.id = 2;
  p.has_state = true;
  p.p_W = {1.23456, 2, 3};
  AgentStatus s;
  s.mode = 2;
  s.solve_time = std::numeric_limits<double>::infinity();
  s.attempt = 3;
  s.peers = {{1, 0.1, 0.25, 0.0}};
  p.status = s;
  p.status_age = 0.1;
  p.silent = false;
  f.planes.push_back(p);
  const auto j = nlohmann::json::parse(frame_json(f));
  EXPECT_TRUE(j["t"].is_null());
  EXPECT_DOUBLE_EQ(j["planes"][0]["p"][0].get<double>(), 1.235);
  EXPECT_EQ(j["planes"][0]["status"]["mode"], "fallback");
  EXPECT_EQ(j["planes"][0]["status"]["attempt"], "cold");
  EXPECT_TRUE(j["planes"][0]["status"]["solve_time"].is_null());
  EXPECT_DOUBLE_EQ(j["planes"][0]["status"]["peers"][0]["loss"].get<double>(), 0.25);
  EXPECT_TRUE(j["closest"].is_null());
}

}  // namespace
}  // namespace wingswarm::viewer
