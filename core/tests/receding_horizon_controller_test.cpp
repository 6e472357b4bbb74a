#include "wingswarm/core/receding_horizon_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "test_support.hpp"
#include "wingswarm/core/integrator.hpp"

namespace wingswarm::core {
namespace {

struct Loop {
  FlightModel model{testing::edge540()};
  RecedingHorizonSettings settings;
  StateVector truth;
  std::unique_ptr<RecedingHorizonController> controller;
  std::unique_ptr<TrajectoryOptimizer> optimizer;

  explicit Loop(double altitude = 2.0) {
    GoalShape shape;
    RecedingHorizonController probe(model, 1, settings,
                                    std::make_unique<BoxPattern>(BoxPatternSettings{}, shape));
    shape.trim = probe.trim_state();
    BoxPatternSettings box;
    box.altitude = altitude;
    controller = std::make_unique<RecedingHorizonController>(
        model, 1, settings, std::make_unique<BoxPattern>(box, shape));
    optimizer = std::make_unique<TrajectoryOptimizer>(model,
                                                      PlannerSettings::defaults(model.parameters()));
    truth = controller->trim_state();
    truth.segment<3>(ix::kPx) << -2.0, -2.0, altitude;  // on the bottom edge, heading +x
  }

  // A fresh controller with settings s on the default box (trim from the current one).
  void use(const RecedingHorizonSettings& s) {
    GoalShape shape;
    shape.trim = controller->trim_state();
    controller = std::make_unique<RecedingHorizonController>(
        model, 1, s, std::make_unique<BoxPattern>(BoxPatternSettings{}, shape));
  }

  // Flies `duration` with perfect measurements; `solve` false makes every solve fail.
  // Returns the largest position error against the tracked plan.
  double fly(double t_begin, double duration, bool solve, bool* limits_ok) {
    double worst = 0.0;
    const AircraftParameters& p = model.parameters();
    const int cycles = static_cast<int>(std::lround(duration / settings.control_period));
    for (int i = 0; i < cycles; ++i) {
      const double t = t_begin + settings.control_period * i;
      const ControlOutput out = controller->update(t, from_state_vector(1, t, truth));
      if (out.planning_due) {
        PlanResult r;
        if (solve) r = optimizer->solve(*controller->planning_problem());
        controller->accept(r, t);
      }
      if (out.tracking) worst = std::max(worst, (truth.head<3>() - out.p_desired).norm());
      *limits_ok = *limits_ok && out.u.allFinite() &&
                   std::abs(out.command.aileron) <= p.deflection_limit + 1e-12 &&
                   std::abs(out.command.elevator) <= p.deflection_limit + 1e-12 &&
                   std::abs(out.command.rudder) <= p.deflection_limit + 1e-12 &&
                   out.command.throttle >= 0.0 && out.command.throttle <= 1.0 &&
                   out.u.head<3>().cwiseAbs().maxCoeff() <= p.surface_rate_limit + 1e-12;
      truth = rk4_integrate(model, truth, out.u, settings.control_period, 5e-3);
    }
    return worst;
  }
};

TEST(RecedingHorizonController, TracksSuccessivePlansOfTheBoxWithSmallErrors) {
  Loop loop;
  bool ok = true;
  const double worst = loop.fly(0.0, 3.0, true, &ok);
  const ControllerStats& s = loop.controller->stats();
  std::printf("  3 s of box: %llu plans accepted of %llu, worst tracking error %.3f m\n",
              static_cast<unsigned long long>(s.accepted),
              static_cast<unsigned long long>(s.requests), worst);
  EXPECT_TRUE(ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kTracking);
  EXPECT_GE(s.accepted, 13u);  // 15 intervals, the first flown before any plan
  EXPECT_EQ(s.failed, 0u);
  EXPECT_LT(worst, 0.1);
  EXPECT_TRUE(loop.truth.allFinite());
}

TEST(RecedingHorizonController, FailedSolvesKeepThePreviousPlanThenFallBackAndClimbIntoTheBand) {
  // GIVEN a plane tracking plans at 1.2 m, below the safe band [1.5, 3.0]
  Loop loop(1.2);
  bool ok = true;
  loop.fly(0.0, 1.0, true, &ok);
  ASSERT_EQ(loop.controller->mode(), CommandMode::kTracking);
  const double plan_end = loop.controller->policy().end_time();
  // WHEN every later solve fails
  loop.fly(1.0, 0.4, false, &ok);
  // THEN it keeps tracking the remaining plan while it lasts...
  EXPECT_EQ(loop.controller->mode(),
            1.4 <= plan_end ? CommandMode::kTracking : CommandMode::kFallback);
  // (and offers that plan, as first shared, to be sent again while it lasts)
  const std::optional<SharedPlan> again = loop.controller->current_shared_plan(1.4);
  EXPECT_EQ(again.has_value(), 1.4 < plan_end);
  if (again) {
    EXPECT_EQ(again->agent_id, 1u);
    EXPECT_EQ(again->start, loop.controller->policy().start_time());
    EXPECT_GT(again->sequence, 0u);
  }
  loop.fly(1.4, 1.6, false, &ok);
  // ...then flies the fallback: finite, within limits, wings level, climbing toward the band
  EXPECT_EQ(loop.controller->mode(), CommandMode::kFallback);
  EXPECT_FALSE(loop.controller->current_shared_plan(3.0).has_value());
  // (and shares its own prediction instead: one horizon of the fallback, from where it is)
  const std::optional<SharedPlan> predicted = loop.controller->fallback_shared_plan(3.0);
  ASSERT_TRUE(predicted.has_value());
  ASSERT_EQ(predicted->knots.size(), 11u);
  EXPECT_LT((predicted->knots.front().p_W - loop.truth.head<3>()).norm(), 0.2);
  const double travelled = (predicted->knots.back().p_W - predicted->knots.front().p_W).norm();
  EXPECT_NEAR(travelled, 4.0, 0.8);  // about a second at cruise speed
  EXPECT_GT(predicted->sequence, 0u);
  EXPECT_EQ(TrajectoryObstacleMap(2).update(*predicted), PlanRejection::kAccepted);
  EXPECT_TRUE(ok);
  EXPECT_GE(loop.controller->stats().failed, 9u);  // one per interval from t = 1.0 to 3.0
  EXPECT_GT(loop.controller->stats().fallback_cycles, 0u);
  EXPECT_LT(std::abs(loop.truth(ix::kRoll)), 0.1);
  const double speed = loop.truth.segment<3>(ix::kVx).norm();
  std::printf("  after 1.6 s of failed solves: z %.3f m, roll %.3f rad, airspeed %.2f m/s\n",
              loop.truth(ix::kPz), loop.truth(ix::kRoll), speed);
  EXPECT_GT(loop.truth(ix::kPz), 1.3);
  EXPECT_NEAR(speed, 4.0, 0.6);
  // AND a later successful solve brings it back to tracking
  loop.fly(3.0, 0.6, true, &ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kTracking);
}

TEST(RecedingHorizonController, FallbackOutsideTheReturnAreaTurnsBackTowardItsCentre) {
  // GIVEN a plane heading +x at x = 2, outside a return area of +-1 m, and no solver
  Loop loop;
  RecedingHorizonSettings s;
  s.return_half_extent = Eigen::Vector2d(1.0, 1.0);
  GoalShape shape;
  shape.trim = loop.controller->trim_state();
  loop.controller = std::make_unique<RecedingHorizonController>(
      loop.model, 1, s, std::make_unique<BoxPattern>(BoxPatternSettings{}, shape));
  loop.truth.segment<3>(ix::kPx) << 2.0, 0.5, 2.0;
  bool ok = true;
  // WHEN it flies the fallback for 3 s
  loop.fly(0.0, 3.0, false, &ok);
  // THEN it has turned around toward the centre, within limits
  EXPECT_TRUE(ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kFallback);
  const double yaw = loop.truth(ix::kYaw);
  const Eigen::Vector2d heading(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d to_center = -loop.truth.segment<2>(ix::kPx);
  std::printf("  after 3 s: at (%.2f, %.2f), heading . to-centre %.2f\n", loop.truth(ix::kPx),
              loop.truth(ix::kPy), heading.dot(to_center.normalized()));
  EXPECT_GT(heading.dot(to_center.normalized()), 0.5);
  EXPECT_LT(loop.truth.segment<2>(ix::kPx).norm(), 9.0);  // wings level: 14 m out
}

TEST(RecedingHorizonController, PassiveUntilThePositionThresholdIsCrossed) {
  Loop loop;
  RecedingHorizonSettings s;
  s.activation_normal = Eigen::Vector3d::UnitX();
  s.activation_offset = -1.5;  // activates once x >= -1.5 (starts at -2, 4 m/s: after ~0.12 s)
  GoalShape shape;
  shape.trim = loop.controller->trim_state();
  loop.controller = std::make_unique<RecedingHorizonController>(
      loop.model, 1, s, std::make_unique<BoxPattern>(BoxPatternSettings{}, shape));
  bool ok = true;
  loop.fly(0.0, 0.06, true, &ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kPassive);
  EXPECT_EQ(loop.controller->stats().requests, 0u);
  loop.fly(0.06, 0.6, true, &ok);
  EXPECT_NE(loop.controller->mode(), CommandMode::kPassive);
  EXPECT_NEAR(loop.controller->stats().activation_time, 0.14, 0.03);
  EXPECT_GT(loop.controller->stats().requests, 0u);
}

TEST(RecedingHorizonController, AReplanningPhasePutsEverySwitchOnItsGrid) {
  // GIVEN a controller whose switches lie on 0.06 + m 0.2 s, activated at once at t = 0.1
  Loop loop;
  RecedingHorizonSettings s;
  s.replan_phase = 0.06;
  loop.use(s);
  std::vector<double> posed;
  for (int i = 5; i < 60; ++i) {
    const double t = 0.02 * i;
    const ControlOutput out = loop.controller->update(t, from_state_vector(1, t, loop.truth));
    if (out.planning_due) {
      posed.push_back(t);
      loop.controller->accept(loop.optimizer->solve(*loop.controller->planning_problem()), t);
    }
    loop.truth = rk4_integrate(loop.model, loop.truth, out.u, 0.02, 5e-3);
  }
  // THEN problems are posed at 0.26, 0.46, ... (not at the activation time 0.1)
  ASSERT_GE(posed.size(), 4u);
  for (std::size_t k = 0; k < posed.size(); ++k) EXPECT_NEAR(posed[k], 0.26 + 0.2 * k, 1e-9);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kTracking);
}

TEST(RecedingHorizonController, FallbackReturnsToItsLaneAltitude) {
  // GIVEN a plane at 2.6 m with lane altitude 2.0 m and no solver
  Loop loop;
  RecedingHorizonSettings s;
  s.fallback_altitude = 2.0;
  loop.use(s);
  loop.truth(ix::kPz) = 2.6;
  bool ok = true;
  // WHEN it flies the fallback for 3 s
  loop.fly(0.0, 3.0, false, &ok);
  // THEN it has descended to its lane (a fallback holding 2.6 m would stay there)
  EXPECT_TRUE(ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kFallback);
  std::printf("  after 3 s of fallback from 2.6 m: z %.3f m\n", loop.truth(ix::kPz));
  EXPECT_NEAR(loop.truth(ix::kPz), 2.0, 0.15);
}

TEST(RecedingHorizonController, LateResultsAreCountedAndIgnored) {
  Loop loop;
  bool ok = true;
  // First cycle poses a problem; the answer never comes before the next switch.
  const ControlOutput first = loop.controller->update(0.0, from_state_vector(1, 0.0, loop.truth));
  ASSERT_TRUE(first.planning_due);
  const PlanResult r = loop.optimizer->solve(*loop.controller->planning_problem());
  for (int i = 1; i <= 10; ++i) {
    loop.controller->update(0.02 * i, from_state_vector(1, 0.02 * i, loop.truth));
  }
  EXPECT_EQ(loop.controller->stats().late, 1u);
  // The answer for t0 = 0.2 no longer matches the problem now pending (t0 = 0.4).
  EXPECT_FALSE(loop.controller->accept(r, 0.2).has_value());
  EXPECT_EQ(loop.controller->stats().accepted, 0u);
  EXPECT_TRUE(ok);
}

TEST(RecedingHorizonController, WithoutAStateItCoastsThenGlidesSharesTheGlideAndReplansWhenItReturns) {
  // GIVEN a plane tracking plans with switches on 0.06 + m 0.2 s, and a problem just posed
  Loop loop;
  RecedingHorizonSettings s;
  s.replan_phase = 0.06;
  loop.use(s);
  bool ok = true;
  loop.fly(0.0, 1.0, true, &ok);
  ASSERT_EQ(loop.controller->mode(), CommandMode::kTracking);
  const double dt = s.control_period;
  double t = 1.0;
  ControlOutput out;
  while (!(out = loop.controller->update(t, from_state_vector(1, t, loop.truth))).planning_due) {
    loop.truth = rk4_integrate(loop.model, loop.truth, out.u, dt, 5e-3);
    t += dt;
  }
  const double posed = loop.controller->planning_problem()->t0;
  const PlanResult unanswered = loop.optimizer->solve(*loop.controller->planning_problem());
  ASSERT_TRUE(unanswered.usable());
  loop.truth = rk4_integrate(loop.model, loop.truth, out.u, dt, 5e-3);
  // WHEN the state is lost for 1 s (longer than the plan it was flying lasts)
  const AircraftParameters& p = loop.model.parameters();
  StateVector at_t = loop.truth;  // the truth at t, as the controller's estimate
  const int coast = static_cast<int>(std::lround(s.failsafe_coast / dt));
  for (int i = 0; i < 50; ++i) {
    t += dt;
    at_t = loop.truth;
    const ControlOutput f = loop.controller->failsafe(t);
    if (i < coast) {
      // THEN first it coasts: the plan flown on from the dead-reckoned state (exact here: the
      // truth is the nominal model)
      EXPECT_TRUE(f.coasting);
      EXPECT_EQ(f.command.mode, CommandMode::kTracking);
      EXPECT_LT((f.x_estimate.head<3>() - at_t.head<3>()).norm(), 1e-6);
    } else {
      // THEN it glides open loop: failsafe, armed, throttle off, no problem posed
      EXPECT_FALSE(f.coasting);
      EXPECT_EQ(f.command.mode, CommandMode::kFailsafe);
      EXPECT_TRUE(f.command.armed);
      EXPECT_EQ(f.command.throttle, 0.0);
      EXPECT_FALSE(f.planning_due);
      EXPECT_EQ(f.share_flight, i == coast);  // the glide shared as the plan is dropped
    }
    EXPECT_LE(f.u.head<3>().cwiseAbs().maxCoeff(), p.surface_rate_limit + 1e-12);
    loop.truth = rk4_integrate(loop.model, loop.truth, f.u, dt, 5e-3);
  }
  EXPECT_TRUE(loop.controller->blind());
  const StateVector& glide = loop.controller->glide_state();
  EXPECT_NEAR(loop.truth(ix::kAileron), glide(ix::kAileron), 1e-9);
  EXPECT_NEAR(loop.truth(ix::kElevator), glide(ix::kElevator), 1e-9);
  EXPECT_EQ(loop.controller->stats().blind_cycles, 50u);
  EXPECT_EQ(loop.controller->stats().coast_cycles, static_cast<std::uint64_t>(coast));
  EXPECT_TRUE(loop.controller->lost());
  EXPECT_EQ(loop.controller->stats().plans_dropped, 1u);
  // ...drops the plan and the answer posed before (both made for a state it no longer knows)...
  EXPECT_TRUE(loop.controller->policy().empty());
  EXPECT_FALSE(loop.controller->current_shared_plan(t).has_value());
  EXPECT_FALSE(loop.controller->accept(unanswered, t, posed).has_value());
  EXPECT_EQ(loop.controller->stats().answers_dropped, 1u);
  // ...and shares the glide dead-reckoned from its last state: where the plane really is
  const std::optional<SharedPlan> gliding = loop.controller->fallback_shared_plan(t);
  ASSERT_TRUE(gliding.has_value());
  ASSERT_EQ(gliding->knots.size(), 11u);
  std::printf("  after 1 s blind: dead reckoning off by %.4f m\n",
              (gliding->knots.front().p_W - at_t.head<3>()).norm());
  EXPECT_LT((gliding->knots.front().p_W - at_t.head<3>()).norm(), 0.02);
  EXPECT_LT(gliding->knots.back().p_W.z(), gliding->knots.front().p_W.z());  // a glide sinks
  // WHEN the state comes back
  t += dt;
  out = loop.controller->update(t, from_state_vector(1, t, loop.truth));
  // THEN a problem is posed at once, for the first switch on the grid at least T ahead, and the
  // fallback flies until its plan takes over there (the dropped plan has ended)
  EXPECT_TRUE(out.resumed);
  EXPECT_TRUE(out.share_flight);
  ASSERT_TRUE(out.planning_due);
  EXPECT_FALSE(loop.controller->blind());
  EXPECT_EQ(out.command.mode, CommandMode::kFallback);
  const double t0 = loop.controller->planning_problem()->t0;
  EXPECT_GE(t0, t + s.replan_interval - 1e-9);
  EXPECT_LT(t0, t + 2.0 * s.replan_interval);
  EXPECT_NEAR(std::remainder(t0 - 0.06, 0.2), 0.0, 1e-9);
  EXPECT_EQ(loop.controller->stats().resumes, 1u);
  // (an answer to a problem of before the loss is still dropped, and leaves this one pending)
  EXPECT_FALSE(loop.controller->accept(unanswered, t, posed).has_value());
  ASSERT_NE(loop.controller->planning_problem(), nullptr);
  const PlanResult fresh = loop.optimizer->solve(*loop.controller->planning_problem());
  ASSERT_TRUE(fresh.usable());
  EXPECT_TRUE(loop.controller->accept(fresh, t, t0).has_value());
  loop.truth = rk4_integrate(loop.model, loop.truth, out.u, dt, 5e-3);
  const double worst = loop.fly(t + dt, 1.0, true, &ok);
  EXPECT_EQ(loop.controller->mode(), CommandMode::kTracking);
  EXPECT_GE(loop.controller->policy().start_time(), t0 - 1e-9);
  EXPECT_LT(worst, 0.15);
  EXPECT_TRUE(ok);
}

TEST(RecedingHorizonController, AStateBackWithinTheCoastGoesOnTrackingThePlan) {
  // GIVEN a plane tracking plans
  Loop loop;
  bool ok = true;
  loop.fly(0.0, 1.04, true, &ok);  // the last switch at 1.0, the next at 1.2
  ASSERT_EQ(loop.controller->mode(), CommandMode::kTracking);
  const double start = loop.controller->policy().start_time();
  // WHEN two cycles come without a state (0.04 s < failsafe_coast)
  const double dt = loop.settings.control_period;
  for (int i = 0; i < 2; ++i) {
    const double t = 1.04 + dt * i;
    const ControlOutput f = loop.controller->failsafe(t);
    EXPECT_TRUE(f.coasting);  // the plan flown on, dead-reckoned
    EXPECT_EQ(f.command.mode, CommandMode::kTracking);
    EXPECT_FALSE(f.share_flight);
    loop.truth = rk4_integrate(loop.model, loop.truth, f.u, dt, 5e-3);
  }
  // THEN the plan is kept and still offered to peers, no glide is shared...
  EXPECT_TRUE(loop.controller->blind());
  EXPECT_FALSE(loop.controller->lost());
  EXPECT_FALSE(loop.controller->policy().empty());
  EXPECT_TRUE(loop.controller->current_shared_plan(1.08).has_value());
  EXPECT_FALSE(loop.controller->fallback_shared_plan(1.08).has_value());
  // ...and when the state is back the plan is tracked on, with no extra problem posed
  const ControlOutput back = loop.controller->update(1.08, from_state_vector(1, 1.08, loop.truth));
  EXPECT_FALSE(back.resumed);
  EXPECT_EQ(back.command.mode, CommandMode::kTracking);
  EXPECT_EQ(loop.controller->policy().start_time(), start);
  EXPECT_EQ(loop.controller->stats().plans_dropped, 0u);
  EXPECT_EQ(loop.controller->stats().resumes, 0u);
}

TEST(RecedingHorizonController, BackInsideTheDroppedPlansTubeItFliesThatPlanAgain) {
  // GIVEN a plane tracking plans
  Loop loop;
  bool ok = true;
  loop.fly(0.0, 1.04, true, &ok);
  ASSERT_EQ(loop.controller->mode(), CommandMode::kTracking);
  const double dt = loop.settings.control_period;
  const int coast = static_cast<int>(std::lround(loop.settings.failsafe_coast / dt));
  // WHEN the state stays away just past the coast (the plan dropped, the glide shared)
  double t = 1.04;
  std::uint32_t glide_sequence = 0;
  for (int i = 0; i <= coast + 1; ++i, t += dt) {
    const ControlOutput f = loop.controller->failsafe(t);
    if (f.share_flight) glide_sequence = loop.controller->fallback_shared_plan(t)->sequence;
    loop.truth = rk4_integrate(loop.model, loop.truth, f.u, dt, 5e-3);
  }
  ASSERT_TRUE(loop.controller->lost());
  ASSERT_GT(glide_sequence, 0u);
  // THEN, the state back two glide cycles later inside the plan's tube, that plan flies again,
  // shared under a number newer than the glide's, while the next plan is solved
  const ControlOutput back = loop.controller->update(t, from_state_vector(1, t, loop.truth));
  EXPECT_TRUE(back.resumed);
  EXPECT_TRUE(back.share_flight);
  EXPECT_TRUE(back.planning_due);
  EXPECT_EQ(back.command.mode, CommandMode::kTracking);
  EXPECT_EQ(loop.controller->stats().plans_resumed, 1u);
  const std::optional<SharedPlan> again = loop.controller->current_shared_plan(t);
  ASSERT_TRUE(again.has_value());
  EXPECT_GT(again->sequence, glide_sequence);
  EXPECT_TRUE(ok);
}

// Straight flight along +x whose goal steps sideways by +-offset at every new problem: each plan
// heads elsewhere than the one it supersedes, as when peers keep moving a plane's goal.
class ZigzagPattern final : public ReferencePattern {
 public:
  ZigzagPattern(GoalShape shape, double offset) : shape_(shape), offset_(offset) {}
  StateVector goal(double /*t0*/, const StateVector& x_start) override {
    side_ = -side_;
    const Eigen::Vector3d p(x_start(ix::kPx) + shape_.speed * shape_.lookahead,
                            side_ * offset_, x_start(ix::kPz));
    return goal_state(shape_, p, 0.0, 0.0);
  }
  void launch_pose(double /*fraction*/, Eigen::Vector3d* p_W, double* yaw) const override {
    *p_W = Eigen::Vector3d(0.0, 0.0, 2.0);
    *yaw = 0.0;
  }
  std::unique_ptr<ReferencePattern> clone() const override {
    return std::make_unique<ZigzagPattern>(*this);
  }

 private:
  GoalShape shape_;
  double offset_;
  double side_ = 1.0;
};

TEST(RecedingHorizonController, PlansThatKeepLeavingTheirPredecessorGrowTheTubeThroughItsSecondWindow) {
  // GIVEN a plane on the nominal model whose every plan heads 3 m to the other side of its
  // predecessor's goal, and a tube that measures after 5 plans
  Loop loop;
  RecedingHorizonSettings s;
  s.tube.min_samples = 5;
  s.tube.window = 20;
  s.tube.delta = 0.5;            // a bound that means something after 17 samples
  s.tube.violation_rate = 0.5;
  s.tube_radius = 0.03;          // rho and epsilon below what these plans part by in 0.2 s
  s.tube_epsilon = 0.02;
  GoalShape shape;
  shape.trim = loop.controller->trim_state();
  loop.controller = std::make_unique<RecedingHorizonController>(
      loop.model, 1, s, std::make_unique<ZigzagPattern>(shape, 1.5));
  loop.truth = loop.controller->trim_state();
  loop.truth.segment<3>(ix::kPx) << 0.0, 0.0, 2.0;
  bool ok = true;
  // WHEN it flies 4 s (20 plans)
  const double worst = loop.fly(0.0, 4.0, true, &ok);
  // THEN the second windows (the superseded plan over the next interval, against rho + epsilon)
  // grow their tube past rho + epsilon, and the published tube is that radius less epsilon,
  // above the first windows' (tracking is near perfect: the plans part, not the plane)
  std::printf("  zigzag: worst tracking %.3f m, first window %.3f m (%zu), second %.3f m (%zu)\n",
              worst, loop.controller->tube().radius(), loop.controller->tube().samples(),
              loop.controller->tube_next().radius(), loop.controller->tube_next().samples());
  EXPECT_TRUE(ok);
  EXPECT_GE(loop.controller->tube_next().samples(), 10u);
  EXPECT_GT(loop.controller->tube_next().radius(), s.tube_radius + s.tube_epsilon + 0.02);
  EXPECT_GT(loop.controller->tube_next().radius() - s.tube_epsilon,
            loop.controller->tube().radius());
  EXPECT_DOUBLE_EQ(loop.controller->tube_radius(),
                   loop.controller->tube_next().radius() - s.tube_epsilon);
  const std::optional<SharedPlan> shared = loop.controller->current_shared_plan(3.9);
  ASSERT_TRUE(shared.has_value());
  EXPECT_DOUBLE_EQ(shared->tube_radius, loop.controller->tube_radius());
}

TEST(RecedingHorizonController, InvalidSettingsThrow) {
  RecedingHorizonSettings s;
  s.replan_interval = 0.21;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s = {};
  s.safe_z_min = 3.5;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s = {};
  s.replan_phase = std::numeric_limits<double>::infinity();
  EXPECT_THROW(s.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::core
