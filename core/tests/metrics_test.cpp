#include "wingswarm/core/metrics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include "test_support.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::core::metrics {
namespace {

constexpr double kDt = 0.01;  // sample interval of the hand-made flights [s]
constexpr double kDeg = std::numbers::pi / 180.0;

using PositionOfTime = std::function<Eigen::Vector3d(double)>;

/// A level plane's state at p_W flying at ground velocity v_W (heading along it, no wind).
StateVector level_state(const Eigen::Vector3d& p_W, const Eigen::Vector3d& v_W) {
  StateVector x = StateVector::Zero();
  x.segment<3>(ix::kPx) = p_W;
  x(ix::kYaw) = v_W.head<2>().norm() > 0.0 ? std::atan2(v_W.y(), v_W.x()) : 0.0;
  x(ix::kVx) = v_W.norm();
  return x;
}

/// A track sampled at t_k = k kDt, k < n, of a level plane along p(t) with velocity v(t).
PlaneTrack make_track(AgentId id, int n, const PositionOfTime& p, const PositionOfTime& v) {
  PlaneTrack track;
  track.plane = id;
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    track.t.push_back(t);
    track.x.push_back(level_state(p(t), v(t)));
    track.v_W.push_back(v(t));
  }
  return track;
}

/// A plane flying a straight line p0 + v t.
PlaneTrack straight_track(AgentId id, int n, const Eigen::Vector3d& p0, const Eigen::Vector3d& v) {
  return make_track(
      id, n, [=](double t) -> Eigen::Vector3d { return p0 + v * t; },
      [=](double) -> Eigen::Vector3d { return v; });
}

/// The message of the std::invalid_argument that `f` throws ("" if it throws none).
std::string invalid_argument_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// Two planes crossing: A along x at 4 m/s, B along y at 3 m/s, both over the origin at t = 5 s,
// B dz higher. Their distance is sqrt(25 (t - 5)^2 + dz^2).

constexpr double kCrossTime = 5.0;
constexpr double kDz = 0.5;
constexpr int kCrossSamples = 1001;  // 0 .. 10 s

double crossing_distance(double t) {
  const double u = t - kCrossTime;
  return std::sqrt((16.0 + 9.0) * u * u + kDz * kDz);
}

FlightRecord crossing_flight() {
  FlightRecord flight;
  flight.planes.push_back(
      straight_track(1, kCrossSamples, {-4.0 * kCrossTime, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(
      straight_track(2, kCrossSamples, {0.0, -3.0 * kCrossTime, 2.0 + kDz}, {0.0, 3.0, 0.0}));
  return flight;
}

TEST(PairwiseDistances, TwoPlanesOnCrossingLinesFollowTheClosedForm) {
  const FlightRecord flight = crossing_flight();
  const std::vector<PairDistances> pairs = pairwise_distances(flight);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].a, 0);
  EXPECT_EQ(pairs[0].b, 1);
  ASSERT_EQ(pairs[0].distance.size(), static_cast<std::size_t>(kCrossSamples));
  for (int k = 0; k < kCrossSamples; ++k) {
    EXPECT_NEAR(pairs[0].distance[static_cast<std::size_t>(k)], crossing_distance(k * kDt), 1e-12)
        << "sample " << k;
  }
}

TEST(PairwiseDistances, PairsAreOrderedWithTheSmallerIndexFirst) {
  FlightRecord flight = crossing_flight();
  flight.planes.push_back(straight_track(3, kCrossSamples, {50.0, 50.0, 2.0}, {0.0, 0.0, 0.0}));
  const std::vector<PairDistances> pairs = pairwise_distances(flight);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(std::make_pair(pairs[0].a, pairs[0].b), std::make_pair(0, 1));
  EXPECT_EQ(std::make_pair(pairs[1].a, pairs[1].b), std::make_pair(0, 2));
  EXPECT_EQ(std::make_pair(pairs[2].a, pairs[2].b), std::make_pair(1, 2));
}

TEST(DistanceStats, MinimumIsTheAltitudeDifferenceAtTheCrossingTime) {
  const DistanceStats stats = distance_stats(crossing_flight());
  EXPECT_NEAR(stats.min_distance, kDz, 1e-12);
  EXPECT_NEAR(stats.min_time, kCrossTime, 1e-9);
  EXPECT_EQ(stats.min_a, 0);
  EXPECT_EQ(stats.min_b, 1);
}

TEST(DistanceStats, MeanClosestPairIsTheTimeMeanOfTheClosestDistance) {
  // A third plane far away never is the closest pair: the mean stays that of the crossing pair.
  FlightRecord flight = crossing_flight();
  flight.planes.push_back(straight_track(3, kCrossSamples, {50.0, 50.0, 2.0}, {0.0, 0.0, 0.0}));
  // Independent reference: composite Simpson on the closed form over [0, 10] s.
  const int intervals = 200000;
  const double duration = (kCrossSamples - 1) * kDt, h = duration / intervals;
  double integral = crossing_distance(0.0) + crossing_distance(duration);
  for (int i = 1; i < intervals; ++i) {
    integral += (i % 2 == 1 ? 4.0 : 2.0) * crossing_distance(i * h);
  }
  integral *= h / 3.0;
  EXPECT_NEAR(distance_stats(flight).mean_closest_pair, integral / duration, 1e-4);
}

TEST(DistanceStats, FewerThanTwoPlanesHaveNoClosestPair) {
  FlightRecord flight = crossing_flight();
  flight.planes.pop_back();
  const DistanceStats stats = distance_stats(flight);
  EXPECT_EQ(stats.min_distance, std::numeric_limits<double>::infinity());
  EXPECT_EQ(stats.min_a, -1);
  EXPECT_EQ(pair_crossings(flight), 0u);
}

TEST(PairCrossings, ACrossingAtHalfAMetreCountsOnce) {
  EXPECT_EQ(pair_crossings(crossing_flight()), 1u);
}

/// Plane 0 at the origin, plane 1 on the x axis at a distance linear between the given knots,
/// one knot per second.
FlightRecord pair_at_distances(const std::vector<double>& knots) {
  const int n = static_cast<int>(knots.size() - 1) * 100 + 1;
  const PositionOfTime distance = [knots](double t) -> Eigen::Vector3d {
    const auto k = std::min(static_cast<std::size_t>(t), knots.size() - 2);
    const double s = t - static_cast<double>(k);
    return {(1.0 - s) * knots[k] + s * knots[k + 1], 0.0, 2.0};
  };
  const PositionOfTime origin = [](double) -> Eigen::Vector3d { return {0.0, 0.0, 2.0}; };
  const PositionOfTime still = [](double) -> Eigen::Vector3d { return Eigen::Vector3d::Zero(); };
  FlightRecord flight;
  flight.planes.push_back(make_track(0, n, origin, still));
  flight.planes.push_back(make_track(1, n, distance, still));
  return flight;
}

TEST(PairCrossings, ASecondDipCountsOnlyAfterAnExcursionBeyondTheRearmDistance) {
  EXPECT_EQ(pair_crossings(pair_at_distances({3.0, 0.8, 1.3, 0.8, 3.0})), 2u);
  EXPECT_EQ(pair_crossings(pair_at_distances({3.0, 0.8, 1.1, 0.8, 3.0})), 1u);
  EXPECT_EQ(pair_crossings(pair_at_distances({3.0, 1.05, 3.0})), 0u);
}

// ---------------------------------------------------------------------------------------------

TEST(Collisions, TwoBoxesOnACollisionCourseTouchOnceAtTheExpectedTime) {
  // Head on along x at 4 m/s each from 10 m apart: noses touch when the centres are one box
  // length apart, at t = (10 - length) / 8; afterwards the boxes overlap until they are past.
  const AirframeBox box{0.6, 0.61, 0.15};
  FlightRecord flight;
  flight.planes.push_back(straight_track(1, 301, {-5.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(straight_track(2, 301, {5.0, 0.0, 2.0}, {-4.0, 0.0, 0.0}));
  const std::vector<Contact> contacts = collisions(flight, box);
  ASSERT_EQ(contacts.size(), 1u);
  const double expected = (10.0 - box.length) / 8.0;
  EXPECT_NEAR(contacts[0].t, expected, kDt + 1e-9);
  EXPECT_EQ(contacts[0].a, 0);
  EXPECT_EQ(contacts[0].b, 1);
  EXPECT_NEAR(contacts[0].centre_distance, box.length, 8.0 * kDt + 1e-9);
}

TEST(Collisions, AirframePartsTouchLaterThanTheirBoxesHeadOnWithAnOffset) {
  // Head on with a 0.5 m lateral offset: the boxes (span 0.61) overlap, so they touch when the
  // centres are one box length apart; of the parts, only the wings (0.61 span, 0.24 chord) can
  // reach each other, once the centres are a chord apart in x.
  const AirframeShape shape = AirframeShape::of(testing::edge540());
  FlightRecord flight;
  flight.planes.push_back(straight_track(1, 301, {-5.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(straight_track(2, 301, {5.0, 0.5, 2.0}, {-4.0, 0.0, 0.0}));
  const std::vector<Contact> hull = collisions(flight, shape.hull);
  const std::vector<Contact> parts = collisions(flight, shape);
  ASSERT_EQ(hull.size(), 1u);
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_NEAR(hull[0].t, (10.0 - shape.hull.length) / 8.0, kDt + 1e-9);
  EXPECT_NEAR(parts[0].t, (10.0 - 0.24) / 8.0, kDt + 1e-9);
  // 0.1 m higher still, wing boxes 0.09 m tall no longer meet: only the hulls (0.15) do.
  flight.planes[1] = straight_track(2, 301, {5.0, 0.5, 2.1}, {-4.0, 0.0, 0.0});
  EXPECT_EQ(collisions(flight, shape.hull).size(), 1u);
  EXPECT_TRUE(collisions(flight, shape).empty());
}

TEST(Collisions, ParallelPlanesOneMetreApartNeverTouch) {
  FlightRecord flight;
  flight.planes.push_back(straight_track(1, 301, {-5.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(straight_track(2, 301, {-5.0, 1.0, 2.0}, {4.0, 0.0, 0.0}));
  EXPECT_TRUE(collisions(flight, AirframeBox{}).empty());
}

// ---------------------------------------------------------------------------------------------

TEST(Violations, ATrackLeavingTheAltitudeBandAndTheAreaOnceCountsOneOfEach) {
  // Below the floor (z = 0.3) over [1, 2) s, beyond x = 4 over [3, 4) s, inside otherwise.
  const PositionOfTime p = [](double t) -> Eigen::Vector3d {
    const bool low = t >= 1.0 - 1e-9 && t < 2.0 - 1e-9;
    const bool out = t >= 3.0 - 1e-9 && t < 4.0 - 1e-9;
    return {out ? 5.0 : 0.0, 0.0, low ? 0.3 : 2.0};
  };
  const PositionOfTime v = [](double) -> Eigen::Vector3d { return {4.0, 0.0, 0.0}; };
  FlightRecord flight;
  flight.planes.push_back(make_track(1, 601, p, v));
  flight.planes.push_back(straight_track(2, 601, {0.0, 1.0, 2.0}, {0.0, 0.0, 0.0}));
  const std::vector<ViolationCounts> counts = violations(flight, Geofence{});
  ASSERT_EQ(counts.size(), 2u);
  EXPECT_EQ(counts[0].altitude, 1u);
  EXPECT_EQ(counts[0].geofence, 1u);
  EXPECT_NEAR(counts[0].time_outside, 2.0, 2.0 * kDt + 1e-9);
  EXPECT_EQ(counts[1].altitude, 0u);
  EXPECT_EQ(counts[1].geofence, 0u);
  EXPECT_EQ(counts[1].time_outside, 0.0);
}

// ---------------------------------------------------------------------------------------------

TEST(AngleOfAttack, IsPositiveWhenTheAirComesFromBelowTheWing) {
  StateVector x = StateVector::Zero();
  x(ix::kVx) = 4.0;
  x(ix::kVz) = -0.4;  // body z up: the plane sinks through the air relative to its body
  EXPECT_NEAR(angle_of_attack(x), std::atan2(0.4, 4.0), 1e-15);
  x(ix::kVz) = 0.4;
  EXPECT_LT(angle_of_attack(x), 0.0);
}

TEST(AngleOfAttack, LevelTrimAtFourMetresPerSecondFliesNoseUpAtASmallPositiveAngle) {
  const FlightModel model(testing::edge540());
  const TrimResult trim = trim_level_flight(model, 4.0);
  ASSERT_TRUE(trim.converged) << trim.message;
  const double alpha = angle_of_attack(trim.x);
  EXPECT_GT(alpha, 0.0);
  EXPECT_LT(alpha, 30.0 * kDeg);
  // Level flight: the flow angle is the nose-up pitch (positive pitch is nose down).
  EXPECT_NEAR(alpha, -trim.x(ix::kPitch), 1e-6);
  // The trim's wing angle (z up, < 0 lifts) is the same flow seen at the wing.
  EXPECT_NEAR(alpha, -trim.wing_angle_of_attack, 1.0 * kDeg);
}

TEST(AngleOfAttack, MeanSkipsSamplesBelowTheMinimumAirspeed) {
  FlightRecord flight;
  PlaneTrack track;
  StateVector fast = StateVector::Zero(), slow = StateVector::Zero();
  fast(ix::kVx) = 4.0;
  fast(ix::kVz) = -0.4;
  slow(ix::kVx) = 0.1;
  slow(ix::kVz) = -0.5;  // 79 degrees, but at 0.5 m/s
  track.t = {0.0, 0.01, 0.02};
  track.x = {fast, slow, fast};
  track.v_W.assign(3, Eigen::Vector3d::Zero());
  flight.planes.push_back(track);
  EXPECT_NEAR(mean_angle_of_attack(flight, 1.0), angle_of_attack(fast), 1e-15);
  EXPECT_NEAR(mean_angle_of_attack(flight, 0.0),
              (2.0 * angle_of_attack(fast) + angle_of_attack(slow)) / 3.0, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// A plane circling at 4 m/s on a 2 m radius at 2 m altitude, counter-clockwise.

constexpr double kRadius = 2.0;
constexpr double kSpeed = 4.0;
constexpr double kOmega = kSpeed / kRadius;  // [rad/s]
constexpr int kCircleSamples = 201;          // 0 .. 2 s
constexpr AgentId kCirclePlane = 7;

StateVector circle_state(double t) {
  StateVector x = StateVector::Zero();
  x(ix::kPx) = kRadius * std::cos(kOmega * t);
  x(ix::kPy) = kRadius * std::sin(kOmega * t);
  x(ix::kPz) = 2.0;
  x(ix::kYaw) = kOmega * t + 0.5 * std::numbers::pi;
  x(ix::kVx) = kSpeed;
  x(ix::kWz) = kOmega;
  return x;
}

/// dx/dt of circle_state: the position rates and the yaw rate.
StateVector circle_rate(double t) {
  StateVector xdot = StateVector::Zero();
  xdot(ix::kPx) = -kSpeed * std::sin(kOmega * t);
  xdot(ix::kPy) = kSpeed * std::cos(kOmega * t);
  xdot(ix::kYaw) = kOmega;
  return xdot;
}

PlaneTrack circle_track() {
  return make_track(
      kCirclePlane, kCircleSamples,
      [](double t) -> Eigen::Vector3d { return circle_state(t).segment<3>(ix::kPx); },
      [](double t) -> Eigen::Vector3d { return circle_rate(t).segment<3>(ix::kPx); });
}

/// A 1 s plan from t0 along the circle, displaced by offset(t) (with no rate of its own: a
/// constant offset displaces the interpolant exactly).
PlanRecord circle_plan(double t0, std::uint32_t sequence, const PositionOfTime& offset,
                       AgentId plane = kCirclePlane) {
  const double h = 0.05;
  std::vector<StateVector> x, xdot;
  for (int k = 0; k <= 20; ++k) {
    const double t = t0 + k * h;
    StateVector xk = circle_state(t);
    xk.segment<3>(ix::kPx) += offset(t);
    x.push_back(xk);
    xdot.push_back(circle_rate(t));
  }
  std::vector<InputVector> u(x.size(), InputVector::Zero());
  return {plane, sequence, HermiteTrajectory(t0, h, std::move(x), std::move(u), std::move(xdot))};
}

PositionOfTime constant_offset(double dz) {
  return [dz](double) -> Eigen::Vector3d { return {0.0, 0.0, dz}; };
}

/// Plans every 0.2 s from t = 0 to 1.8 s, all displaced by dz.
std::vector<PlanRecord> circle_plans(double dz) {
  std::vector<PlanRecord> plans;
  for (std::uint32_t i = 0; i < 10; ++i) {
    plans.push_back(circle_plan(0.2 * i, i, constant_offset(dz)));
  }
  return plans;
}

double max_of(const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); }
double min_of(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

TEST(TrackingErrors, APlanBuiltFromTheCircleReproducesIt) {
  const PlanRecord plan = circle_plan(0.3, 0, constant_offset(0.0));
  for (double t = 0.3; t <= 1.3; t += 0.003) {
    EXPECT_LT((plan.plan.state(t) - circle_state(t)).segment<3>(ix::kPx).norm(), 1e-5) << t;
  }
}

TEST(TrackingErrors, AgainstThePlanThatWasFlownAreZero) {
  const std::vector<double> errors = tracking_errors(circle_track(), circle_plans(0.0));
  ASSERT_EQ(errors.size(), static_cast<std::size_t>(kCircleSamples));
  EXPECT_LT(max_of(errors), 1e-5);
}

TEST(TrackingErrors, AgainstAPlanOffsetByTwentyCentimetresAreTwentyCentimetres) {
  const std::vector<double> errors = tracking_errors(circle_track(), circle_plans(0.2));
  ASSERT_EQ(errors.size(), static_cast<std::size_t>(kCircleSamples));
  EXPECT_NEAR(max_of(errors), 0.2, 1e-5);
  EXPECT_NEAR(min_of(errors), 0.2, 1e-5);
}

TEST(TrackingErrors, FollowTheNewestPlanOfTheTracksPlaneAndSkipSamplesBeforeTheFirst) {
  std::vector<PlanRecord> plans;
  plans.push_back(circle_plan(1.0, 2, constant_offset(0.3)));
  plans.push_back(circle_plan(0.5, 1, constant_offset(0.1)));               // out of order
  plans.push_back(circle_plan(0.0, 0, constant_offset(5.0), /*plane=*/8));  // another plane's
  // Starts at 0.6000000000000001, just after the sample at 0.6: it is tracked from that sample.
  plans.push_back(circle_plan(0.2 * 3, 3, constant_offset(0.2)));
  const std::vector<double> errors = tracking_errors(circle_track(), plans);
  ASSERT_EQ(errors.size(), static_cast<std::size_t>(kCircleSamples - 50));  // from t = 0.5
  for (std::size_t i = 0; i < errors.size(); ++i) {
    const double t = 0.5 + static_cast<double>(i) * kDt;
    const double offset = t < 0.6 - 1e-9 ? 0.1 : (t < 1.0 - 1e-9 ? 0.2 : 0.3);
    EXPECT_NEAR(errors[i], offset, 1e-5) << "t = " << t;
  }
}

TEST(PlanDeviations, AnOffsetOfThirtyCentimetresStaysInsideTheTubeAndFortyLeavesIt) {
  const TubeSettings tube;  // rho 0.35, epsilon 0.15, T 0.2
  for (const PlanDeviation& d : plan_deviations(circle_track(), circle_plans(0.3), tube)) {
    EXPECT_NEAR(d.max_error_first, 0.3, 1e-5);
    EXPECT_FALSE(d.left_tube) << "t0 = " << d.t0;
  }
  for (const PlanDeviation& d : plan_deviations(circle_track(), circle_plans(0.4), tube)) {
    EXPECT_NEAR(d.max_error_first, 0.4, 1e-5);
    EXPECT_TRUE(d.left_tube) << "t0 = " << d.t0;
  }
}

TEST(PlanDeviations, TheSecondHalfOfTheWindowIsAllowedRhoPlusEpsilon) {
  const TubeSettings tube;
  const double t0 = 0.4, switch_time = t0 + tube.interval;
  for (double deviation : {0.45, 0.55}) {
    // The plan follows the flight until t0 + T and is displaced by `deviation` after it.
    const PositionOfTime step = [=](double t) -> Eigen::Vector3d {
      return {0.0, 0.0, t <= switch_time + 1e-9 ? 0.0 : deviation};
    };
    const std::vector<PlanDeviation> d =
        plan_deviations(circle_track(), {circle_plan(t0, 3, step)}, tube);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_TRUE(d[0].complete);
    EXPECT_EQ(d[0].sequence, 3u);
    EXPECT_DOUBLE_EQ(d[0].t0, t0);
    EXPECT_LT(d[0].max_error_first, 1e-5);
    EXPECT_NEAR(d[0].max_error_second, deviation, 1e-5);
    EXPECT_EQ(d[0].left_tube, deviation > tube.rho + tube.epsilon) << deviation;
  }
}

TEST(PlanDeviations, WindowsTheFlightDoesNotCoverAreIncomplete) {
  std::vector<PlanRecord> plans = circle_plans(0.1);
  plans.push_back(circle_plan(2.5, 10, constant_offset(0.1)));   // after the flight
  plans.push_back(circle_plan(-0.1, 11, constant_offset(0.1)));  // before its first sample
  plans.push_back(circle_plan(0.3, 12, constant_offset(0.1), /*plane=*/8));
  const std::vector<PlanDeviation> d = plan_deviations(circle_track(), plans, TubeSettings{});
  ASSERT_EQ(d.size(), 12u);  // this plane's plans only, in order of t0
  for (std::size_t i = 1; i < d.size(); ++i) EXPECT_LT(d[i - 1].t0, d[i].t0);
  EXPECT_EQ(d.front().sequence, 11u);
  EXPECT_FALSE(d.front().complete);
  for (std::size_t i = 1; i <= 9; ++i) {  // t0 = 0 .. 1.6: the flight ends at 2.0 = 1.6 + 2T
    EXPECT_TRUE(d[i].complete) << "t0 = " << d[i].t0;
    EXPECT_NEAR(d[i].max_error_second, 0.1, 1e-5);
  }
  EXPECT_NEAR(d[10].t0, 1.8, 1e-12);
  EXPECT_FALSE(d[10].complete);
  EXPECT_EQ(d[10].max_error_second, 0.0);  // (2.0, 2.2] was not flown
  EXPECT_FALSE(d[11].complete);
  EXPECT_EQ(d[11].max_error_first, 0.0);
  EXPECT_EQ(d[11].max_error_second, 0.0);
}

// ---------------------------------------------------------------------------------------------

TEST(Ecdf, GivesTheFractionOfSamplesAtMostX) {
  const Ecdf f({3.0, 1.0, 2.0, 2.0, 5.0});
  ASSERT_EQ(f.size(), 5u);
  EXPECT_DOUBLE_EQ(f(0.0), 0.0);
  EXPECT_DOUBLE_EQ(f(1.0), 0.2);
  EXPECT_DOUBLE_EQ(f(2.0), 0.6);
  EXPECT_DOUBLE_EQ(f(2.5), 0.6);
  EXPECT_DOUBLE_EQ(f(5.0), 1.0);
  EXPECT_DOUBLE_EQ(f(9.0), 1.0);
  EXPECT_EQ(f.sorted(), (std::vector<double>{1.0, 2.0, 2.0, 3.0, 5.0}));
}

TEST(Ecdf, QuantileIsTheSmallestSampleWhoseFReachesQ) {
  const Ecdf f({3.0, 1.0, 2.0, 2.0, 5.0});
  EXPECT_EQ(f.quantile(0.2), 1.0);
  EXPECT_EQ(f.quantile(0.21), 2.0);
  EXPECT_EQ(f.quantile(0.6), 2.0);
  EXPECT_EQ(f.quantile(0.61), 3.0);
  EXPECT_EQ(f.quantile(1.0), 5.0);
  std::vector<double> ten;
  for (int i = 1; i <= 10; ++i) ten.push_back(i);
  const Ecdf g(ten);
  EXPECT_EQ(g.quantile(0.3), 3.0);  // 0.3 * 10 is 3.0000000000000004 in binary
  EXPECT_EQ(g.quantile(0.93), 10.0);
  EXPECT_EQ(g.quantile(0.7), 7.0);
}

TEST(Ecdf, NaNsAreDroppedAndBadQuantilesThrow) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Ecdf f({nan, 1.0, nan, 2.0});
  EXPECT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f(1.0), 0.5);
  EXPECT_THROW(static_cast<void>(f.quantile(0.0)), std::invalid_argument);
  EXPECT_THROW(static_cast<void>(f.quantile(1.5)), std::invalid_argument);
  const Ecdf empty({nan});
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_DOUBLE_EQ(empty(1.0), 0.0);
  EXPECT_THROW(static_cast<void>(empty.quantile(0.5)), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------

std::vector<Eigen::Vector3d> box_corners(const Eigen::Vector3d& dims) {
  AirframePose pose;
  return airframe_corners({dims.x(), dims.y(), dims.z()}, pose);
}

TEST(ConvexHullVolume, UnitCubeCornersEncloseOne) {
  EXPECT_NEAR(convex_hull_volume(box_corners({1.0, 1.0, 1.0})), 1.0, 1e-12);
}

TEST(ConvexHullVolume, ARotatedSevenBySevenByOneAndAHalfBoxEncloses73Point5) {
  AirframePose pose;
  pose.p_W = {1.0, -2.0, 3.0};
  pose.r_WB =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  EXPECT_NEAR(convex_hull_volume(airframe_corners({7.0, 7.0, 1.5}, pose)), 73.5, 1e-9);
}

TEST(ConvexHullVolume, ARegularTetrahedronEnclosesEdgeCubedOverSixRootTwo) {
  // Alternate corners of the cube [-1, 1]^3: edge 2 sqrt(2), volume 8 / 3.
  const std::vector<Eigen::Vector3d> tetra{
      {1.0, 1.0, 1.0}, {1.0, -1.0, -1.0}, {-1.0, 1.0, -1.0}, {-1.0, -1.0, 1.0}};
  const double edge = (tetra[0] - tetra[1]).norm();
  EXPECT_NEAR(edge, 2.0 * std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(convex_hull_volume(tetra), edge * edge * edge / (6.0 * std::sqrt(2.0)), 1e-12);
}

TEST(ConvexHullVolume, RandomPointsInsideACubeAddNothingToItsCorners) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3d> points = box_corners({2.0, 2.0, 2.0});
  for (int i = 0; i < 2000; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  std::shuffle(points.begin(), points.end(), rng);
  EXPECT_NEAR(convex_hull_volume(points), 8.0, 1e-9);
}

TEST(ConvexHullVolume, DegenerateSetsEncloseNothingAndPrintNothing) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<Eigen::Vector3d> flat, tilted, line;
  const Eigen::Vector3d a(1.0, 0.5, -0.2), b(-0.3, 1.0, 0.4);
  for (int i = 0; i < 50; ++i) {
    flat.emplace_back(u(rng), u(rng), 1.5);
    tilted.push_back(u(rng) * a + u(rng) * b);
    line.push_back(u(rng) * a);
  }
  std::vector<Eigen::Vector3d> with_nan = box_corners({1.0, 1.0, 1.0});
  with_nan[3].y() = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Eigen::Vector3d> three{{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 1.0, 1.0}};
  const std::vector<Eigen::Vector3d> same(6, Eigen::Vector3d(1.0, 2.0, 3.0));

  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(convex_hull_volume(flat), 0.0);
  EXPECT_LT(convex_hull_volume(tilted), 1e-9);
  EXPECT_EQ(convex_hull_volume(line), 0.0);
  EXPECT_EQ(convex_hull_volume(with_nan), 0.0);
  EXPECT_EQ(convex_hull_volume(three), 0.0);
  EXPECT_EQ(convex_hull_volume({}), 0.0);
  EXPECT_EQ(convex_hull_volume(same), 0.0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}

TEST(AirframeCorners, AreTheBoxCornersRotatedIntoTheWorld) {
  const AirframeBox box{0.6, 0.4, 0.2};
  AirframePose pose;
  pose.p_W = {1.0, 2.0, 3.0};
  pose.r_WB = rotation_matrix(Eigen::Vector3d(0.0, 0.0, 0.5 * std::numbers::pi));  // nose to +y
  const std::vector<Eigen::Vector3d> c = airframe_corners(box, pose);
  ASSERT_EQ(c.size(), 8u);
  Eigen::Vector3d lo = c.front(), hi = c.front();
  for (const Eigen::Vector3d& p : c) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    EXPECT_NEAR((p - pose.p_W).norm(), 0.5 * std::sqrt(0.36 + 0.16 + 0.04), 1e-12);
  }
  EXPECT_NEAR((hi - lo).x(), 0.4, 1e-12);  // the span now lies along x
  EXPECT_NEAR((hi - lo).y(), 0.6, 1e-12);
  EXPECT_NEAR((hi - lo).z(), 0.2, 1e-12);
}

// ---------------------------------------------------------------------------------------------

TEST(SwarmEnergyDensity, BoxEstimateReproducesThePapersTable) {
  EXPECT_LT(std::abs(box_energy_density(25, 2.5, 18.0, {375.0, 375.0, 375.0}) - 0.000192), 5e-7);
  EXPECT_LT(std::abs(box_energy_density(10, 0.3, 2.0, {6.0, 6.0, 1.0}) - 0.167), 5e-4);
  EXPECT_LT(std::abs(box_energy_density(4, 0.12, 4.0, {7.0, 7.0, 1.5}) - 0.0522), 5e-5);
  EXPECT_THROW(box_energy_density(4, 0.12, 4.0, {7.0, 0.0, 1.5}), std::invalid_argument);
}

TEST(SwarmEnergyDensity, FourLevelPlanesAtTheCornersOfARectangleFillTheHullOfTheirBoxes) {
  // Corners of a 3 m x 2 m rectangle at 2 m altitude, all flying along x at 4 m/s: the hull of
  // the (axis-aligned) boxes is the rectangle grown by a box length and span, one box high.
  const AirframeBox box{0.6, 0.61, 0.15};
  const double mass = 0.12, speed = 4.0;
  FlightRecord flight;
  AgentId id = 1;
  for (const Eigen::Vector3d& corner :
       {Eigen::Vector3d(0.0, 0.0, 2.0), Eigen::Vector3d(3.0, 0.0, 2.0),
        Eigen::Vector3d(3.0, 2.0, 2.0), Eigen::Vector3d(0.0, 2.0, 2.0)}) {
    flight.planes.push_back(straight_track(id++, 3, corner, {speed, 0.0, 0.0}));
  }
  const double volume = (3.0 + box.length) * (2.0 + box.span) * box.height;
  const double energy = 4.0 * 0.5 * mass * speed * speed;
  const std::vector<SwarmDensitySample> sed = swarm_energy_density(flight, mass, box);
  ASSERT_EQ(sed.size(), 3u);
  for (std::size_t k = 0; k < sed.size(); ++k) {
    EXPECT_DOUBLE_EQ(sed[k].t, static_cast<double>(k) * kDt);
    EXPECT_NEAR(sed[k].volume, volume, 1e-9);
    EXPECT_NEAR(sed[k].kinetic_energy, energy, 1e-12);
    EXPECT_NEAR(sed[k].energy_density, energy / volume, 1e-9);
    EXPECT_NEAR(sed[k].mass_density, 4.0 * mass / volume, 1e-9);
  }
  const SeriesStats stats = energy_density_stats(sed);
  EXPECT_NEAR(stats.mean, energy / volume, 1e-9);
  EXPECT_NEAR(stats.max, energy / volume, 1e-9);
  EXPECT_NEAR(mass_density_stats(sed).mean, 4.0 * mass / volume, 1e-9);
}

TEST(SwarmEnergyDensity, ThreePlanesInOneHorizontalPlaneEncloseTheHeightOfTheirBoxes) {
  // Level boxes over the triangle (0,0), (4,0), (0,3): the hull is the triangle grown by the
  // box (area A + length * height_y + span * width_x + length * span) times the box height.
  const AirframeBox box{0.6, 0.61, 0.15};
  FlightRecord flight;
  flight.planes.push_back(straight_track(1, 1, {0.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(straight_track(2, 1, {4.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  flight.planes.push_back(straight_track(3, 1, {0.0, 3.0, 2.0}, {4.0, 0.0, 0.0}));
  const double area = 6.0 + box.length * 3.0 + box.span * 4.0 + box.length * box.span;
  const std::vector<SwarmDensitySample> sed = swarm_energy_density(flight, 0.12, box);
  ASSERT_EQ(sed.size(), 1u);
  EXPECT_GT(sed[0].volume, 0.0);
  EXPECT_NEAR(sed[0].volume, area * box.height, 1e-9);
}

TEST(SwarmEnergyDensity, StatsAreTheTimeMeanAndTheMaximum) {
  std::vector<SwarmDensitySample> series(3);
  for (int k = 0; k < 3; ++k) series[static_cast<std::size_t>(k)].t = k;
  series[0].energy_density = 1.0;
  series[1].energy_density = 3.0;
  series[2].energy_density = 2.0;
  const SeriesStats stats = energy_density_stats(series);
  EXPECT_DOUBLE_EQ(stats.mean, 2.25);  // trapezoids: (2 + 2.5) / 2
  EXPECT_DOUBLE_EQ(stats.max, 3.0);
  const SeriesStats none = energy_density_stats({});
  EXPECT_EQ(none.mean, 0.0);
  EXPECT_EQ(none.max, 0.0);
}

// ---------------------------------------------------------------------------------------------

bool names(const std::string& message, const std::string& plane, const std::string& sample) {
  return message.find(plane) != std::string::npos && message.find(sample) != std::string::npos;
}

TEST(FlightRecord, ValidateNamesThePlaneAndSampleOfAMismatch) {
  const auto three = [] {
    FlightRecord f;
    for (AgentId id = 0; id < 3; ++id) {
      f.planes.push_back(straight_track(id, 6, {0.0, id * 1.0, 2.0}, {4.0, 0.0, 0.0}));
    }
    return f;
  };
  EXPECT_NO_THROW(three().validate());

  FlightRecord f = three();
  f.planes[1].x.pop_back();
  std::string m = invalid_argument_message([&] { f.validate(); });
  EXPECT_TRUE(names(m, "plane 1", "sample 5")) << m;

  f = three();
  f.planes[2].v_W.resize(4);
  m = invalid_argument_message([&] { f.validate(); });
  EXPECT_TRUE(names(m, "plane 2", "sample 4")) << m;

  f = three();
  f.planes[0].t[3] = f.planes[0].t[2];
  m = invalid_argument_message([&] { f.validate(); });
  EXPECT_TRUE(names(m, "plane 0", "sample 3")) << m;

  f = three();
  f.planes[2].t[4] += 0.003;
  m = invalid_argument_message([&] { f.validate(); });
  EXPECT_TRUE(names(m, "plane 2", "sample 4")) << m;

  f = three();
  f.planes[1].t.pop_back();
  f.planes[1].x.pop_back();
  f.planes[1].v_W.pop_back();
  m = invalid_argument_message([&] { f.validate(); });
  EXPECT_TRUE(names(m, "plane 1", "sample 5")) << m;

  // The metrics check their flight.
  EXPECT_THROW(pairwise_distances(f), std::invalid_argument);
  EXPECT_THROW(swarm_energy_density(f, 0.12, AirframeBox{}), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::core::metrics
