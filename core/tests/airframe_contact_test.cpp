#include "wingswarm/core/airframe_contact.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <numbers>

#include "test_support.hpp"

namespace wingswarm::core {
namespace {

TEST(AirframeContact, BoxesSideBySideTouchAtOneSpanApart) {
  const AirframeBox box = AirframeBox::of(testing::edge540());
  AirframePose a, b;
  b.p_W = {0.0, box.span - 0.01, 0.0};
  EXPECT_TRUE(airframes_intersect(box, a, box, b));
  b.p_W = {0.0, box.span + 0.01, 0.0};
  EXPECT_FALSE(airframes_intersect(box, a, box, b));
  EXPECT_NEAR(airframe_distance(box, a, box, b), 0.01, 1e-6);
}

TEST(AirframeContact, OrientationMattersAPlaneRolledNinetyDegreesIsThin) {
  const AirframeBox box = AirframeBox::of(testing::edge540());
  AirframePose a, b;
  // 0.4 m apart sideways: level wings (span 0.61) overlap, both knife-edge (height 0.15) do not.
  b.p_W = {0.0, 0.4, 0.0};
  EXPECT_TRUE(airframes_intersect(box, a, box, b));
  const Eigen::Matrix3d roll90 =
      Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  a.r_WB = roll90;
  b.r_WB = roll90;
  EXPECT_FALSE(airframes_intersect(box, a, box, b));
}

TEST(AirframeContact, FarApartBoxesNeverIntersect) {
  const AirframeBox box;
  AirframePose a, b;
  b.p_W = {3.0, 0.0, 0.0};
  EXPECT_FALSE(airframes_intersect(box, a, box, b));
  EXPECT_NEAR(airframe_distance(box, a, box, b), 3.0 - box.length, 1e-6);
}

}  // namespace
}  // namespace wingswarm::core
