#include "wingswarm/core/geofence.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"
#include "wingswarm/core/trajectory_optimizer.hpp"

namespace wingswarm::core {
namespace {

TEST(Geofence, MarginIsTheDistanceToTheNearestFace) {
  const Geofence f;
  EXPECT_NEAR(f.margin({0.0, 0.0, 2.0}), 1.5, 1e-12);  // altitude faces at 0.5 and 4.0
  EXPECT_NEAR(f.margin({3.9, 0.0, 2.0}), 0.1, 1e-12);
  EXPECT_NEAR(f.margin({4.2, 0.0, 2.0}), -0.2, 1e-12);
  EXPECT_FALSE(f.horizontal_inside({4.2, 0.0, 2.0}));
  EXPECT_FALSE(f.altitude_inside({0.0, 0.0, 0.3}));
}

TEST(Geofence, ConstrainSetsThePlannersPositionBoundsInsideTheVolume) {
  const Geofence f;
  PlannerSettings p = PlannerSettings::defaults(testing::edge540());
  f.constrain(&p, 0.3);
  EXPECT_DOUBLE_EQ(p.x_min(0), -3.7);
  EXPECT_DOUBLE_EQ(p.x_max(1), 3.7);
  EXPECT_DOUBLE_EQ(p.x_min(2), 0.8);
  EXPECT_DOUBLE_EQ(p.x_max(2), 3.7);
  EXPECT_NO_THROW(p.validate());
}

TEST(GeofenceMonitor, CountsOneViolationPerExcursionAndTheTimeOutside) {
  GeofenceMonitor m{Geofence{}};
  const double dt = 0.01;
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += dt) m.update(t, dt, {0.0, 0.0, 2.0});
  for (int i = 0; i < 20; ++i, t += dt) m.update(t, dt, {0.0, 0.0, 0.3});  // below the floor
  for (int i = 0; i < 10; ++i, t += dt) m.update(t, dt, {0.0, 0.0, 2.0});
  for (int i = 0; i < 5; ++i, t += dt) m.update(t, dt, {4.5, 0.0, 2.0});   // outside the area
  EXPECT_EQ(m.altitude_violations(), 1u);
  EXPECT_EQ(m.horizontal_violations(), 1u);
  EXPECT_NEAR(m.time_outside(), 0.25, 1e-9);
  EXPECT_NEAR(m.worst_excursion(), 0.5, 1e-12);
  EXPECT_NEAR(m.first_violation_time(), 0.1, 1e-9);
}

}  // namespace
}  // namespace wingswarm::core
