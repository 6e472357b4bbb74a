// PlaneTrackers: binding rigid bodies to planes and the silence watchdog.

#include <gtest/gtest.h>

#include "plane_trackers.hpp"

namespace wingswarm::mocap {
namespace {

RigidBodyObservation natnet_body(std::int32_t id, double t, double x) {
  RigidBodyObservation b;
  b.id = id;
  b.p_M = {x, 1.0, 0.0};
  b.source_time = t;
  b.stamp = t + 100.0;
  b.receipt = t + 100.001;
  b.frame_number = static_cast<std::uint64_t>(t * 100.0);
  return b;
}

std::vector<PlaneBinding> bindings() {
  PlaneBinding by_name;
  by_name.agent_id = 1;
  by_name.rigid_body_name = "Alpha";
  PlaneBinding by_id;
  by_id.agent_id = 2;
  by_id.rigid_body_id = 7;
  return {by_name, by_id};
}

TEST(PlaneTrackers, BindsNatNetBodiesByIdAndByModelName) {
  PlaneTrackers t(bindings(), AxisConversion(UpAxis::kY, 0, Eigen::Vector3d::Zero()), {});
  EXPECT_TRUE(t.observe(natnet_body(7, 1.0, 0.5)).has_value());
  // "Alpha" is unknown until the model definitions name body 3.
  EXPECT_FALSE(t.observe(natnet_body(3, 1.0, 0.5)).has_value());
  EXPECT_EQ(t.unbound_observations(), 1u);
  t.set_rigid_body_names({{3, "Alpha"}, {4, "Other"}});
  const auto s = t.observe(natnet_body(3, 1.01, 0.5));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->agent_id, 1u);
  // Converted from Y up: (x, y, z)_M = (0.5, 1, 0) -> (0.5, 0, 1)_W.
  EXPECT_EQ(s->p_W, Eigen::Vector3d(0.5, 0.0, 1.0));
  EXPECT_DOUBLE_EQ(s->stamp, 101.01);
}

TEST(PlaneTrackers, BindsVrpnBodiesByNameAndSensor) {
  PlaneBinding b;
  b.agent_id = 4;
  b.rigid_body_name = "Plane1";
  b.sensor = 1;
  PlaneTrackers t({b}, AxisConversion(), {});
  RigidBodyObservation o;
  o.name = "Plane1";
  o.sensor = 0;
  EXPECT_FALSE(t.observe(o).has_value());
  o.sensor = 1;
  EXPECT_TRUE(t.observe(o).has_value());
}

TEST(PlaneTrackers, AZeroQuaternionIsTrackingLoss) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  auto o = natnet_body(7, 1.0, 0.0);
  o.q_MR = Eigen::Quaterniond(0, 0, 0, 0);
  const auto s = t.observe(o);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, core::StateQuality::kTrackingLost);
}

TEST(PlaneTrackers, SilenceIsTrackingLostWhileTheStreamLivesAndStaleWhenItDies) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  t.observe(natnet_body(3, 1.0, 0.0));
  t.observe(natnet_body(7, 1.0, 0.0));
  EXPECT_TRUE(t.check_silence(101.010, 0.015, true, 0.005).empty());
  t.observe(natnet_body(7, 1.01, 0.0));  // only body 7 keeps coming
  const auto lost = t.check_silence(101.0175, 0.015, true, 0.005);
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_EQ(lost[0].agent_id, 1u);
  EXPECT_EQ(lost[0].quality, core::StateQuality::kTrackingLost);
  const auto stale = t.check_silence(101.03, 0.015, false, 0.005);
  ASSERT_EQ(stale.size(), 1u);
  EXPECT_EQ(stale[0].agent_id, 2u);
  EXPECT_EQ(stale[0].quality, core::StateQuality::kStale);
}

TEST(PlaneTrackers, AStreamThatStopsMidFrameIsStaleForTheBodiesSentFirst) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  auto alpha = natnet_body(3, 1.0, 0.0);
  auto bravo = natnet_body(7, 1.0, 0.0);
  bravo.receipt = alpha.receipt + 0.0003;  // VRPN: Bravo's message came in a later read
  t.observe(alpha);
  t.observe(bravo);
  // Alpha times out first, the stream still alive by its last receipt (Bravo's): the same frame.
  const auto first = t.check_silence(alpha.receipt + 0.0151, 0.015, true, 0.005);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].agent_id, 1u);
  EXPECT_EQ(first[0].quality, core::StateQuality::kStale);
  const auto second = t.check_silence(bravo.receipt + 0.0151, 0.015, false, 0.005);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].quality, core::StateQuality::kStale);
}

TEST(PlaneTrackers, FramesReceivedTogetherAreStillFramesApart) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  auto bravo = natnet_body(7, 1.0, 0.0);  // Bravo's last frame...
  auto alpha = natnet_body(3, 1.01, 0.0);  // ... and the next, without Bravo, in the same read
  alpha.receipt = bravo.receipt;
  t.observe(bravo);
  t.observe(alpha);
  const auto lost = t.check_silence(bravo.receipt + 0.0151, 0.015, true, 0.005);
  ASSERT_EQ(lost.size(), 2u);  // Alpha too: nothing of the stream came after
  EXPECT_EQ(lost[0].agent_id, 1u);
  EXPECT_EQ(lost[0].quality, core::StateQuality::kStale);
  EXPECT_EQ(lost[1].agent_id, 2u);
  EXPECT_EQ(lost[1].quality, core::StateQuality::kTrackingLost);
}

// A body observed at server time t, received at swarm time `receipt`.
RigidBodyObservation received(std::int32_t id, double t, double receipt) {
  auto b = natnet_body(id, t, 0.0);
  b.receipt = receipt;
  return b;
}

// The server's clock starts over, after a restart notice (a new connection, a NatNet server
// change: the parameter is true) or without one (a silent reset, seen as a much older frame).
class ClockStartsOver : public ::testing::TestWithParam<bool> {};

TEST_P(ClockStartsOver, APlaneNotSeenSinceIsLostOnceTheStreamIsBack) {
  const bool notice = GetParam();
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  t.observe(received(3, 50.0, 200.0));
  t.observe(received(7, 50.0, 200.0));
  if (notice) t.restart();
  // Alpha comes back on the new clock, Bravo does not.
  t.observe(received(3, 0.5, 200.005));
  t.observe(received(3, 0.51, 200.010));
  EXPECT_EQ(t.clock_resets(), notice ? 0u : 1u);  // a restart already started the clock over
  const auto s = t.check_silence(200.016, 0.015, true, 0.005);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].agent_id, 2u);
  EXPECT_EQ(s[0].quality, core::StateQuality::kTrackingLost);
}

INSTANTIATE_TEST_SUITE_P(PlaneTrackers, ClockStartsOver, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& i) {
                           return i.param ? "AfterARestart" : "SilentlyWithoutOne";
                         });

TEST(PlaneTrackers, NothingSinceARestartIsTheStreamsSilence) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  t.observe(received(3, 50.0, 200.0));
  t.observe(received(7, 50.01, 200.01));
  t.restart();
  const auto s = t.check_silence(200.03, 0.015, true, 0.005);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].quality, core::StateQuality::kStale);
  EXPECT_EQ(s[1].quality, core::StateQuality::kStale);
}

TEST(PlaneTrackers, AClosedConnectionIsStaleEvenRightAfterItsLastSample) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  t.observe(natnet_body(7, 1.0, 0.0));
  t.observe(natnet_body(3, 1.01, 0.0));
  const auto s = t.check_silence(101.001 + 0.016, 0.015, false, 0.005);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].agent_id, 2u);
  EXPECT_EQ(s[0].quality, core::StateQuality::kStale);
}

TEST(PlaneTrackers, AReorderedOlderFrameDoesNotTakeTheStreamsTimeBack) {
  PlaneTrackers t(bindings(), AxisConversion(), {});
  t.set_rigid_body_names({{3, "Alpha"}});
  t.observe(received(7, 1.0, 100.0));    // Bravo's last frame
  t.observe(received(3, 1.01, 100.01));  // the stream went on without Bravo...
  t.observe(received(3, 0.999, 100.011));  // ... and an older datagram of Alpha's arrives late
  EXPECT_EQ(t.clock_resets(), 0u);
  EXPECT_EQ(t.estimator(0).counters().out_of_order, 1u);
  const auto s = t.check_silence(100.0151, 0.015, true, 0.005);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].agent_id, 2u);
  EXPECT_EQ(s[0].quality, core::StateQuality::kTrackingLost);
}

TEST(PlaneTrackers, DuplicateBindingsAreAClearError) {
  auto b = bindings();
  b[1].agent_id = 1;
  EXPECT_THROW(PlaneTrackers(b, AxisConversion(), {}), std::invalid_argument);
  b = bindings();
  b.push_back(b[0]);
  b.back().agent_id = 9;
  EXPECT_THROW(PlaneTrackers(b, AxisConversion(), {}), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::mocap
