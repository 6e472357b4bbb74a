#include "wingswarm/dds/conversions.hpp"

#include <gtest/gtest.h>

#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <cmath>
#include <limits>

namespace wingswarm::dds {
namespace {

TEST(Conversions, TimeRoundTripsToTheNanosecond) {
  for (double t : {0.0, 1.5, 1356.1167, 1e6 + 0.999999999, -2.25}) {
    EXPECT_NEAR(from_msg_time(to_msg_time(t)), t, 1e-9) << t;
    EXPECT_LT(to_msg_time(t).nanosec(), 1000000000U);
  }
}

TEST(Conversions, MalformedNanosecondsAreRejected) {
  msg::State m;
  m.stamp().nanosec(1000000000U);
  std::string why;
  EXPECT_FALSE(from_msg(m, &why).has_value());
  EXPECT_NE(why.find("stamp"), std::string::npos);
}

TEST(Conversions, StateWithNaNOrUnknownQualityIsRejectedWithAReason) {
  core::MeasuredState s;
  s.agent_id = 3;
  s.p_W = {1, 2, 3};
  msg::State m = to_msg(s);
  ASSERT_TRUE(from_msg(m).has_value());
  m.position()[1] = std::numeric_limits<double>::quiet_NaN();
  std::string why;
  EXPECT_FALSE(from_msg(m, &why).has_value());
  EXPECT_NE(why.find("agent 3"), std::string::npos);
  m = to_msg(s);
  m.quality(200);
  EXPECT_FALSE(from_msg(m, &why).has_value());
  EXPECT_NE(why.find("quality"), std::string::npos);
}

TEST(Conversions, CommandOutsideItsRangeIsRejected) {
  core::ActuatorCommand c;
  c.throttle = 0.4;
  c.mode = core::CommandMode::kTracking;
  msg::Command m = to_msg(c);
  ASSERT_TRUE(from_msg(m).has_value());
  EXPECT_EQ(from_msg(m)->mode, core::CommandMode::kTracking);
  m.throttle(1.5);
  EXPECT_FALSE(from_msg(m).has_value());
  m.throttle(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(from_msg(m).has_value());
  m = to_msg(c);
  m.elevator(std::nan(""));
  EXPECT_FALSE(from_msg(m).has_value());
}

TEST(Conversions, StateVectorRoundTripRotatesVelocityBetweenFrames) {
  core::StateVector x = core::StateVector::Zero();
  x.segment<3>(core::ix::kRoll) << 0.1, -0.3, 2.0;
  x.segment<3>(core::ix::kVx) << 4.0, 0.2, -1.0;
  x(core::ix::kThrust) = 0.7;
  const core::MeasuredState s = core::from_state_vector(1, 2.0, x);
  EXPECT_NEAR(s.v_W.norm(), x.segment<3>(core::ix::kVx).norm(), 1e-12);
  core::StateVector actuators = core::StateVector::Zero();
  actuators(core::ix::kThrust) = 0.7;
  EXPECT_LT((core::to_state_vector(s, actuators) - x).norm(), 1e-12);
}

TEST(Conversions, AFullPlanFitsWellInsideOneDatagram) {
  core::SharedPlan plan;
  plan.agent_id = 7;
  plan.start = 12.5;
  for (std::size_t i = 0; i < core::kMaxPlanKnots; ++i) {
    core::PlanKnot k;
    k.t = 0.1 * static_cast<double>(i);
    k.p_W = {1.0 * static_cast<double>(i), 2.0, 3.0};
    plan.knots.push_back(k);
  }
  msg::Trajectory m = to_msg(plan);
  msg::TrajectoryPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  ASSERT_TRUE(type.serialize(&m, &payload));
  EXPECT_LT(payload.length, 1200u) << "one UDP datagram, well under a 1500-byte MTU with headers";
  const core::SharedPlan back = from_msg(m);
  ASSERT_EQ(back.knots.size(), core::kMaxPlanKnots);
  EXPECT_NEAR(back.knots[5].t, 0.5, 1e-6);
  EXPECT_NEAR(back.start, 12.5, 1e-9);
  plan.knots.push_back(core::PlanKnot{});
  EXPECT_THROW(to_msg(plan), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::dds
