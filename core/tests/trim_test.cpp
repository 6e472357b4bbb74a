#include "wingswarm/core/trim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cstdio>

#include "test_support.hpp"
#include "wingswarm/core/integrator.hpp"

namespace wingswarm::core {
namespace {

using testing::edge540;

constexpr double kDeg = 180.0 / M_PI;

TEST(Trim, LevelFlightTrimsFrom3To7MetresPerSecondWithThrottleInsideTheRange) {
  const FlightModel model(edge540());
  std::printf("\n  level-flight trim, %s\n", model.parameters().name.c_str());
  std::printf("  %6s %9s %9s %9s %9s %9s\n", "V m/s", "pitch deg", "AoA deg", "elev deg",
              "thrust N", "throttle");
  for (double v = 3.0; v <= 7.0 + 1e-9; v += 0.5) {
    const TrimResult t = trim_level_flight(model, v);
    ASSERT_TRUE(t.converged) << "V = " << v << ": " << t.message;
    EXPECT_TRUE(t.feasible(model.parameters())) << "V = " << v;
    const double throttle = t.u(iu::kThrottle);
    EXPECT_GT(throttle, 0.0);
    EXPECT_LT(throttle, 1.0);
    // The trimmed state really is an equilibrium of the full 16-state model.
    const StateVector xdot = model.f(t.x, t.u);
    EXPECT_LT(xdot.segment<10>(ix::kRoll).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_NEAR(xdot(ix::kPz), 0.0, 1e-8);
    EXPECT_NEAR(xdot(ix::kPx), v, 1e-8);
    std::printf("  %6.1f %9.2f %9.2f %9.2f %9.3f %9.3f\n", v, t.x(ix::kPitch) * kDeg,
                t.wing_angle_of_attack * kDeg, t.x(ix::kElevator) * kDeg, t.x(ix::kThrust),
                throttle);
  }
}

TEST(Trim, AtFourMetresPerSecondTheWingFliesAtTensOfDegreesAngleOfAttack) {
  const FlightModel model(edge540());
  const TrimResult t = trim_level_flight(model, 4.0);
  ASSERT_TRUE(t.converged);
  // Negative alpha = flow from below the plate (z up), i.e. lifting.
  EXPECT_LT(t.wing_angle_of_attack, -10.0 / kDeg);
  EXPECT_GT(t.wing_angle_of_attack, -60.0 / kDeg);
}

TEST(Trim, AngleOfAttackFallsAsAirspeedRises) {
  const FlightModel model(edge540());
  double previous = -M_PI;
  for (double v = 3.0; v <= 7.0 + 1e-9; v += 1.0) {
    const TrimResult t = trim_level_flight(model, v);
    ASSERT_TRUE(t.converged);
    EXPECT_GT(t.wing_angle_of_attack, previous);
    previous = t.wing_angle_of_attack;
  }
}

TEST(Trim, TwoMetreRadiusLevelTurnAtFourMetresPerSecondTrimsBothWays) {
  const FlightModel model(edge540());
  for (double radius : {2.0, -2.0}) {
    const TrimResult t = trim_level_turn(model, 4.0, radius);
    ASSERT_TRUE(t.converged) << "radius " << radius << ": " << t.message;
    EXPECT_TRUE(t.feasible(model.parameters()));
    const StateVector xdot = model.f(t.x, t.u);
    // Steady: body velocity and rates constant, yaw rate V/R, no climb.
    EXPECT_LT(xdot.segment<6>(ix::kVx).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_NEAR(xdot(ix::kYaw), 4.0 / radius, 1e-8);
    EXPECT_NEAR(xdot(ix::kPz), 0.0, 1e-8);
    EXPECT_NEAR(xdot.segment<2>(ix::kPx).norm(), 4.0, 1e-8);
    // Banked into the turn: a left turn lowers the left wing (negative roll).
    EXPECT_LT(t.x(ix::kRoll) * radius, 0.0);
    std::printf("  turn R = %+.1f m at 4 m/s: roll %.1f deg, pitch %.1f deg, AoA %.1f deg, "
                "aileron %.1f, elevator %.1f, rudder %.1f deg, throttle %.3f\n",
                radius, t.x(ix::kRoll) * kDeg, t.x(ix::kPitch) * kDeg,
                t.wing_angle_of_attack * kDeg, t.x(ix::kAileron) * kDeg,
                t.x(ix::kElevator) * kDeg, t.x(ix::kRudder) * kDeg, t.u(iu::kThrottle));
  }
}

TEST(Trim, FlyingTheTurnTrimTracesTheCircle) {
  const FlightModel model(edge540());
  const TrimResult t = trim_level_turn(model, 4.0, 2.0);
  ASSERT_TRUE(t.converged);
  // A quarter turn, open loop, stays on the 2 m circle (centre at +2 m to the left of the start,
  // since the velocity starts along the track angle).
  const Eigen::Vector3d v_W = rotation_matrix(t.x.segment<3>(ix::kRoll)) * t.x.segment<3>(ix::kVx);
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(v_W).normalized();
  const Eigen::Vector3d centre = t.x.segment<3>(ix::kPx) + 2.0 * left;
  StateVector x = t.x;
  for (int i = 0; i < 10; ++i) {
    x = rk4_integrate(model, x, t.u, 0.0785, 1e-3);
    EXPECT_NEAR((x.segment<3>(ix::kPx) - centre).head<2>().norm(), 2.0, 0.02);
    EXPECT_NEAR(x(ix::kPz), 0.0, 0.02);
  }
}

TEST(Trim, GlidingWithThrottleZeroFromLevelTrimSettlesIntoASteadyDescent) {
  // Cutting the throttle from level trim at 5 m/s, surfaces held: the plane pitches down and
  // enters a descending glide; the phugoid that the cut excites is lightly damped (see the
  // eigenvalue test below) but decays, and nothing diverges.
  const FlightModel model(edge540());
  const TrimResult level = trim_level_flight(model, 5.0);
  ASSERT_TRUE(level.converged);
  StateVector x = level.x;
  const InputVector u = InputVector::Zero();
  std::vector<double> speed, altitude;
  for (int i = 0; i < 1000; ++i) {
    x = rk4_step(model, x, u, 0.01);
    ASSERT_TRUE(x.allFinite()) << "diverged at t = " << (i + 1) * 0.01;
    const Eigen::Vector3d v_W = rotation_matrix(x.segment<3>(ix::kRoll)) * x.segment<3>(ix::kVx);
    speed.push_back(v_W.norm());
    altitude.push_back(x(ix::kPz));
    ASSERT_LT(std::abs(x(ix::kPitch)), 0.8);
    ASSERT_GT(v_W.norm(), 2.0);
    ASSERT_LT(v_W.norm(), 10.0);
  }
  auto peak_to_peak = [&](int from, int to) {
    const auto [lo, hi] = std::minmax_element(speed.begin() + from, speed.begin() + to);
    return *hi - *lo;
  };
  const double early = peak_to_peak(0, 400), late = peak_to_peak(600, 1000);
  EXPECT_LT(late, 0.7 * early) << "the phugoid decays";
  // A steady descent: every 2 s window ends lower than it started.
  for (int w = 0; w + 200 <= 1000; w += 200) {
    EXPECT_LT(altitude[static_cast<std::size_t>(w + 199)], altitude[static_cast<std::size_t>(w)]);
  }
  EXPECT_NEAR(x(ix::kRoll), 0.0, 1e-6);  // symmetric: no roll-off
  std::printf("  glide: speed peak-to-peak %.2f m/s in 0-4 s, %.2f m/s in 6-10 s; "
              "altitude lost in 10 s %.2f m\n", early, late, -x(ix::kPz));
}

TEST(Trim, GlideEquilibriumHasStableLongitudinalModes) {
  const FlightModel model(edge540());
  const TrimResult g = trim_glide(model, 5.0);
  ASSERT_TRUE(g.converged);
  StateVector xdot;
  StateMatrix a;
  InputMatrix b;
  model.linearize(g.x, g.u, &xdot, &a, &b);
  // Longitudinal subsystem: pitch, elevator, thrust, v_x, v_z, w_y (altitude and x are neutral).
  const int idx[] = {ix::kPitch, ix::kElevator, ix::kThrust, ix::kVx, ix::kVz, ix::kWy};
  Eigen::Matrix<double, 6, 6> lon;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) lon(r, c) = a(idx[r], idx[c]);
  const Eigen::VectorXcd eig = Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>>(lon).eigenvalues();
  std::printf("  glide at 5 m/s, longitudinal eigenvalues:");
  for (int i = 0; i < eig.size(); ++i) {
    std::printf(" (%.3f%+.3fi)", eig(i).real(), eig(i).imag());
    // Elevator is an integrator of its rate input (eigenvalue 0): not a flight mode.
    if (std::abs(eig(i)) > 1e-9) {
      EXPECT_LT(eig(i).real(), 0.0);
    }
  }
  std::printf("\n");
}

TEST(Trim, GlideTrimIsAnEquilibriumAtZeroThrottle) {
  const FlightModel model(edge540());
  const TrimResult g = trim_glide(model, 5.0);
  ASSERT_TRUE(g.converged) << g.message;
  EXPECT_LT(g.flight_path_angle, 0.0);
  EXPECT_LT(model.f(g.x, g.u).segment<10>(ix::kRoll).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Trim, NonPositiveAirspeedIsRejectedWithAMessage) {
  const FlightModel model(edge540());
  const TrimResult t = trim_level_flight(model, 0.0);
  EXPECT_FALSE(t.converged);
  EXPECT_FALSE(t.message.empty());
  EXPECT_FALSE(trim_level_turn(model, 4.0, 0.0).converged);
}

}  // namespace
}  // namespace wingswarm::core
