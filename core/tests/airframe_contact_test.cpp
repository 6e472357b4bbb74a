#include "wingswarm/core/airframe_contact.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <numbers>
#include <random>

#include "test_support.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/frames.hpp"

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

TEST(AirframeShape, TheEdge540PartsLieInsideTheirHull) {
  const AircraftParameters aircraft = testing::edge540();
  const AirframeShape shape = AirframeShape::of(aircraft);
  ASSERT_EQ(shape.parts.size(), aircraft.airframe_parts.size());
  const Eigen::Vector3d half(0.5 * shape.hull.length, 0.5 * shape.hull.span,
                             0.5 * shape.hull.height);
  for (const AirframeShape::Part& p : shape.parts) {
    const Eigen::Vector3d reach =
        p.centre_B.cwiseAbs() + 0.5 * Eigen::Vector3d(p.box.length, p.box.span, p.box.height);
    EXPECT_LE((reach - half).maxCoeff(), 1e-12);
  }
  // Without parts the shape is the box.
  AircraftParameters plain = aircraft;
  plain.airframe_parts.clear();
  const AirframeShape box_shape = AirframeShape::of(plain);
  ASSERT_EQ(box_shape.parts.size(), 1u);
  EXPECT_EQ(box_shape.parts[0].box.span, aircraft.span);
}

TEST(AirframeShape, BoxCornersThatOverlapAreANearMissNotACollision) {
  const AircraftParameters aircraft = testing::edge540();
  const AirframeBox box = AirframeBox::of(aircraft);
  const AirframeShape shape = AirframeShape::of(aircraft);
  AirframePose a, b;
  // Offset diagonally in the level plane: the boxes' corners overlap (0.55 < 0.60 in x and
  // 0.58 < 0.61 in y), but the wing's chord (0.24 m) ends well before the other's wing, and a
  // fuselage is 0.05 m wide.
  b.p_W = {0.55, 0.58, 0.0};
  EXPECT_TRUE(airframes_intersect(box, a, box, b));
  EXPECT_FALSE(airframes_intersect(shape, a, shape, b));
  const double gap = airframe_distance(shape, a, shape, b);
  EXPECT_GT(gap, 0.2);
  EXPECT_EQ(airframe_distance(box, a, box, b), 0.0);
}

TEST(AirframeShape, APartOutsideTheHullIsStillChecked) {
  // Built in code, not loaded (the loader refuses such a part): a boom 1 m ahead of the hull.
  AirframeShape shape = AirframeShape::box_only(AirframeBox{0.2, 0.2, 0.1});
  shape.parts.push_back({Eigen::Vector3d(1.0, 0.0, 0.0), AirframeBox{0.2, 0.2, 0.1}});
  EXPECT_NEAR(shape.bounding_radius(), 1.0 + shape.hull.circumradius(), 1e-12);
  AirframePose a, b;
  // Nose to nose: b turned round, 2.1 m ahead. The booms overlap by 0.1 m, the hulls 1.9 m apart.
  b.p_W = {2.1, 0.0, 0.0};
  b.r_WB = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(airframes_intersect(shape, a, shape, b));
  EXPECT_FALSE(airframes_intersect(shape.hull, a, shape.hull, b));
}

TEST(AirframeShape, WingtipsThatOverlapCollide) {
  const AirframeShape shape = AirframeShape::of(testing::edge540());
  AirframePose a, b;
  b.p_W = {0.0, 0.60, 0.0};  // wingtips overlap by 1 cm
  EXPECT_TRUE(airframes_intersect(shape, a, shape, b));
  EXPECT_EQ(airframe_distance(shape, a, shape, b), 0.0);
  b.p_W = {0.0, 0.62, 0.0};  // 1 cm apart
  EXPECT_FALSE(airframes_intersect(shape, a, shape, b));
  EXPECT_NEAR(airframe_distance(shape, a, shape, b), 0.01, 1e-6);
}

TEST(AirframeShape, PartsFollowTheAttitudeAndTheHullBoundsTheirDistance) {
  const AircraftParameters aircraft = testing::edge540();
  const AirframeBox box = AirframeBox::of(aircraft);
  const AirframeShape shape = AirframeShape::of(aircraft);
  // b flies 0.35 m above a; rolled 90 degrees its wing reaches down 0.305 m: parts touch.
  AirframePose a, b;
  b.p_W = {0.0, 0.0, 0.35};
  EXPECT_FALSE(airframes_intersect(shape, a, shape, b));
  b.r_WB = Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(airframes_intersect(shape, a, shape, b));
  // Seeded random poses: the parts are never closer than their hulls.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    a.p_W = 0.5 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    b.p_W = 0.5 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    a.r_WB = rotation_matrix(Eigen::Vector3d(3.0 * u(rng), 1.5 * u(rng), 3.0 * u(rng)));
    b.r_WB = rotation_matrix(Eigen::Vector3d(3.0 * u(rng), 1.5 * u(rng), 3.0 * u(rng)));
    const bool parts = airframes_intersect(shape, a, shape, b);
    if (parts) {
      EXPECT_TRUE(airframes_intersect(box, a, box, b)) << i;
    }
    EXPECT_GE(airframe_distance(shape, a, shape, b) + 1e-9, airframe_distance(box, a, box, b)) << i;
    EXPECT_EQ(parts, airframe_distance(shape, a, shape, b) == 0.0) << i;
  }
}

}  // namespace
}  // namespace wingswarm::core
