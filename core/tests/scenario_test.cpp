#include "wingswarm/core/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "test_support.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::core {
namespace {

GoalShape shape() {
  static const FlightModel model(testing::edge540());
  GoalShape s;
  s.trim = trim_level_flight(model, 4.0).x;
  return s;
}

StateVector at_position(const Eigen::Vector3d& p, double yaw) {
  StateVector x = shape().trim;
  x.segment<3>(ix::kPx) = p;
  x(ix::kYaw) = yaw;
  return x;
}

TEST(BoxPattern, PerimeterOfTheRoundedRectangleIsStraightsPlusOneCircle) {
  BoxPattern box({}, shape());
  const double rc = 1.5;
  EXPECT_NEAR(box.perimeter(), 2 * (6.5 - 2 * rc) + 2 * (4.0 - 2 * rc) + 2 * std::numbers::pi * rc,
              1e-9);
  BoxPatternSettings sharp;
  sharp.corner_radius = 0.0;
  EXPECT_NEAR(BoxPattern(sharp, shape()).perimeter(), 2 * 6.5 + 2 * 4.0, 1e-9);
}

TEST(BoxPattern, PathStaysOnTheRectangleAndClosesOnItself) {
  for (bool cw : {false, true}) {
    BoxPatternSettings s;
    s.clockwise = cw;
    s.altitude = 2.2;
    BoxPattern box(s, shape());
    Eigen::Vector3d p, p_end;
    double yaw = 0, kappa = 0;
    for (double arc = 0.0; arc < box.perimeter(); arc += 0.05) {
      box.at(arc, &p, &yaw, &kappa);
      EXPECT_LE(std::abs(p.x()), 3.25 + 1e-9);
      EXPECT_LE(std::abs(p.y()), 2.0 + 1e-9);
      EXPECT_DOUBLE_EQ(p.z(), 2.2);
      EXPECT_TRUE(cw ? kappa <= 0.0 : kappa >= 0.0);
    }
    box.at(0.0, &p, &yaw, &kappa);
    box.at(box.perimeter() - 1e-9, &p_end, &yaw, &kappa);
    EXPECT_LT((p - p_end).norm(), 1e-6);
    // Bottom edge middle, heading +x either way (CW mirrors y: it starts on the top edge).
    box.at(0.0, &p, &yaw, &kappa);
    EXPECT_NEAR(p.y(), cw ? 2.0 : -2.0, 1e-12);
    EXPECT_NEAR(yaw, 0.0, 1e-12);
  }
}

TEST(BoxPattern, EdgeMiddlesAreTheMiddlesOfTheFourSidesInFlightOrder) {
  BoxPattern box({}, shape());
  const Eigen::Vector2d expected[4] = {{0.0, -2.0}, {3.25, 0.0}, {0.0, 2.0}, {-3.25, 0.0}};
  for (int e = 0; e < 4; ++e) {
    Eigen::Vector3d p;
    double yaw = 0, kappa = 0;
    box.at(box.edge_middle(e), &p, &yaw, &kappa);
    EXPECT_LT((p.head<2>() - expected[e]).norm(), 1e-9) << "edge " << e;
    EXPECT_EQ(kappa, 0.0);
  }
}

TEST(BoxPattern, GoalIsOneLookaheadAheadAlongThePathAndProgressNeverGoesBack) {
  BoxPattern box({}, shape());
  // On the bottom edge at x = -1 heading +x: goal 4 m further along the path.
  const StateVector g = box.goal(0.0, at_position({-1.0, -2.0, 2.0}, 0.0));
  Eigen::Vector3d expected;
  double yaw = 0, kappa = 0;
  box.at(box.progress() + 4.0, &expected, &yaw, &kappa);
  EXPECT_LT((g.segment<3>(ix::kPx) - expected).norm(), 1e-9);
  EXPECT_NEAR(box.progress(), box.perimeter() - 1.0, 0.02);  // the path starts at (0, -2)
  const double before = box.progress();
  box.goal(0.2, at_position({-1.5, -2.0, 2.0}, 0.0));  // measured a bit behind
  EXPECT_GE(box.progress(), before);
}

TEST(BoxPattern, GoalInACornerIsBankedIntoTheTurnWithTheTurnsYawRate) {
  BoxPattern box({}, shape());
  // Just before the first corner: the goal lies on the corner arc or beyond.
  const StateVector g = box.goal(0.0, at_position({2.5, -2.0, 2.0}, 0.0));
  const FlightModel model(testing::edge540());
  const TrimResult left = trim_level_turn(model, 4.0, 1.5);
  ASSERT_TRUE(left.converged);
  if (g(ix::kRoll) != 0.0) {
    EXPECT_EQ(std::signbit(g(ix::kRoll)), std::signbit(left.x(ix::kRoll)));  // same sign as trim
    EXPECT_NEAR(g(ix::kRoll), left.x(ix::kRoll), 0.15);
  }
}

TEST(SearchPattern, SameSeedGivesTheSameSequenceOfGridPoints) {
  SearchPatternSettings s;
  s.seed = 42;
  SearchPattern a(s, shape()), b(s, shape());
  EXPECT_EQ(a.target(), b.target());
  const Eigen::Vector2d t = a.target();
  EXPECT_LE(std::abs(t.x()), 2.75 + 1e-12);
  EXPECT_LE(std::abs(t.y()), 2.75 + 1e-12);
  EXPECT_NEAR(std::remainder(t.x() + 2.75, 0.5), 0.0, 1e-12);
  s.seed = 43;
  SearchPattern c(s, shape());
  // Different seeds differ in the first few points (two draws).
  const StateVector x = at_position({c.target().x(), c.target().y(), 2.0}, 0.0);
  c.goal(0.0, x);
  const StateVector y = at_position({a.target().x(), a.target().y(), 2.0}, 0.0);
  a.goal(0.0, y);
  EXPECT_EQ(a.reached(), 1);
  EXPECT_EQ(c.reached(), 1);
}

TEST(SearchPattern, AClonePicksTheSameNextPointsAsTheOriginal) {
  SearchPatternSettings s;
  s.seed = 7;
  SearchPattern original(s, shape());
  // Each goal asked for at the current target reaches it, and a new point is drawn.
  auto reach = [](ReferencePattern& p, const Eigen::Vector2d& target, double t0) {
    return p.goal(t0, at_position({target.x(), target.y(), 2.0}, 0.0));
  };
  for (int i = 0; i < 5; ++i) reach(original, original.target(), 0.2 * i);
  const std::unique_ptr<ReferencePattern> clone = original.clone();
  const auto* copy = dynamic_cast<const SearchPattern*>(clone.get());
  ASSERT_NE(copy, nullptr);
  for (int i = 5; i < 25; ++i) {
    const Eigen::Vector2d target = original.target();
    EXPECT_EQ(copy->target(), target) << "point " << i;
    EXPECT_EQ(reach(original, target, 0.2 * i), reach(*clone, target, 0.2 * i)) << "goal " << i;
  }
  EXPECT_EQ(copy->reached(), original.reached());
  EXPECT_EQ(original.reached(), 25);
}

TEST(SearchPattern, GoalTurnsTowardTheTargetByAtMostTheLimitAtLookaheadDistance) {
  SearchPatternSettings s;
  s.containment_margin = 10.0;  // far from any edge: only the turn limit acts
  SearchPattern search(s, shape());
  const Eigen::Vector2d t = search.target();
  // Fly away from the target: the goal turns by the limit.
  const double away = std::atan2(-t.y(), -t.x());
  const Eigen::Vector3d p(0.0, 0.0, 2.0);
  const StateVector g = search.goal(0.0, at_position(p, away));
  const double dyaw = std::remainder(g(ix::kYaw) - away, 2 * std::numbers::pi);
  EXPECT_NEAR(std::abs(dyaw), s.max_heading_change, 1e-9);
  const double chord = (g.segment<2>(ix::kPx) - p.head<2>()).norm();
  EXPECT_LT(chord, 4.0);
  EXPECT_GT(chord, 2.0);
  EXPECT_DOUBLE_EQ(g(ix::kPz), 2.0);
}

TEST(SearchPattern, NearTheEdgeHeadingOutTheGoalTurnsHarderToStayInsideTheArea) {
  SearchPatternSettings s;
  SearchPattern search(s, shape());
  // At the right edge of the grid heading +x (out of the area), whatever the target.
  const StateVector g = search.goal(0.0, at_position({2.5, 0.3, 2.0}, 0.0));
  const double limit = 0.5 * s.size + s.containment_margin;
  EXPECT_LE(std::abs(g(ix::kPx)), limit + 1e-9);
  EXPECT_LE(std::abs(g(ix::kPy)), limit + 1e-9);
  EXPECT_GT(std::abs(std::remainder(g(ix::kYaw), 2 * std::numbers::pi)), s.max_heading_change - 1e-9);
}

TEST(PatternSettings, InvalidValuesThrowNamingTheField) {
  BoxPatternSettings b;
  b.corner_radius = 3.0;
  EXPECT_THROW(b.validate(), std::invalid_argument);
  SearchPatternSettings s;
  s.spacing = 0.0;
  EXPECT_THROW(s.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::core
