#include "wingswarm/agent/planning_agent.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::agent {
namespace {

// One plane of the default 1-plane box, its agent, and a truth flown on the nominal model.
struct Loop {
  SwarmConfig config = [] {
    SwarmConfig c = SwarmConfig::defaults(core::default_aircraft_file());
    c.scenario.planes = 1;
    return c;
  }();
  core::FlightModel model{core::load_aircraft(config.aircraft_file)};
  double now = 0.0;  // the agent's clock [s], advanced by hand
  std::unique_ptr<PlanningAgent> agent;
  core::StateVector truth;
  double t = 0.0;

  Loop() {
    PlaneSetup s = plane_setup(config, model, 0);
    truth = core::StateVector::Zero();
    const core::TrimResult trim = core::trim_level_flight(model, config.agent.controller.cruise_speed);
    truth = trim.x;
    const Eigen::Vector3d heading(std::cos(s.yaw), std::sin(s.yaw), 0.0);
    truth.segment<3>(core::ix::kPx) = s.p_launch + 0.05 * heading;  // past the activation plane
    truth(core::ix::kYaw) = s.yaw;
    agent = std::make_unique<PlanningAgent>(model, s.id, std::move(s.settings), std::move(s.pattern),
                                            [this] { return now; });
  }
  core::MeasuredState measured() const { return core::from_state_vector(1, t, truth); }
  // Control cycles until one poses a problem; that cycle's output.
  core::ControlOutput until_planning_due() {
    for (int i = 0; i < 100; ++i) {
      const core::ControlOutput out = agent->update(t, measured());
      if (out.planning_due) return out;
      advance(out);
    }
    ADD_FAILURE() << "no planning step in 100 cycles";
    return {};
  }
  void advance(const core::ControlOutput& out) {
    const double dt = config.agent.controller.control_period;
    truth = core::rk4_integrate(model, truth, out.u, dt, 5e-3);
    t += dt;
  }
  // Flies `seconds`, solving every request at once; returns the fresh plans published.
  int fly(double seconds) {
    int fresh = 0;
    const double end = t + seconds;
    while (t < end) {
      const core::ControlOutput out = agent->update(t, measured());
      if (out.planning_due) {
        std::optional<PlanRequest> request = agent->take_request();
        EXPECT_TRUE(request.has_value());
        if (request && agent->finish(agent->solve(*request), t).fresh) ++fresh;
      }
      advance(out);
    }
    return fresh;
  }
};

TEST(PlanningAgent, FliesItsPatternPlanningEveryIntervalAndSharingEachNewPlan) {
  Loop loop;
  const int fresh = loop.fly(2.0);
  const AgentStats s = loop.agent->stats();
  EXPECT_EQ(loop.agent->mode(), core::CommandMode::kTracking);
  EXPECT_GE(s.solves, 9u);  // every 0.2 s
  EXPECT_EQ(static_cast<std::uint64_t>(fresh), s.controller.accepted + 1)
      << "each usable plan is shared once; the last is not switched to yet";
  EXPECT_EQ(s.republished, 0u);
  EXPECT_GT(s.iterations_sum, 0.0);
}

TEST(PlanningAgent, ASolveDependsOnlyOnItsRequestWarmStartIncluded) {
  // GIVEN an agent flying, with a warm start passed in its pending request
  Loop loop;
  loop.fly(1.0);
  loop.until_planning_due();
  std::optional<PlanRequest> request = loop.agent->take_request();
  ASSERT_TRUE(request.has_value());
  ASSERT_NE(request->problem().warm_start, nullptr) << "the previous plan's multipliers";
  ASSERT_NE(request->problem().initial_guess, nullptr);
  // WHEN it is solved twice, and a copy taken later once more
  const PlanOutcome a = loop.agent->solve(*request);
  const PlanOutcome b = loop.agent->solve(*request);
  std::optional<PlanRequest> again = loop.agent->take_request();
  const PlanOutcome c = loop.agent->solve(*again);
  // THEN the three are the same solve: the optimizers keep no state between solves
  ASSERT_TRUE(a.result.usable()) << a.result.message;
  EXPECT_EQ(a.taken, Attempt::kWarm);
  for (const PlanOutcome* o : {&b, &c}) {
    EXPECT_EQ(o->iterations, a.iterations);
    EXPECT_EQ(o->result.plan.knot_states(), a.result.plan.knot_states());
    EXPECT_EQ(o->result.warm_start.lambda_defects, a.result.warm_start.lambda_defects);
  }
}

TEST(PlanningAgent, AFailedIntervalPublishesTheCurrentPlanAgainUnderItsNumber) {
  Loop loop;
  loop.fly(1.0);
  loop.until_planning_due();
  const std::optional<PlanRequest> request = loop.agent->take_request();
  ASSERT_TRUE(request.has_value());
  PlanOutcome failed;
  failed.t0 = request->problem().t0;  // the outcome of that request
  failed.result.status = core::SolveStatus::kInfeasible;
  const Publication pub = loop.agent->finish(std::move(failed), loop.t);
  ASSERT_TRUE(pub.plan.has_value());
  EXPECT_FALSE(pub.fresh);
  EXPECT_EQ(loop.agent->stats().republished, 1u);
  EXPECT_EQ(loop.agent->stats().controller.failed, 1u);
}

TEST(PlanningAgent, AttemptsStopAtTheRequestsDeadlineAndSayWhy) {
  Loop loop;
  loop.until_planning_due();
  std::optional<PlanRequest> request = loop.agent->take_request();
  ASSERT_TRUE(request.has_value());
  loop.now = 10.0;
  request->deadline = 5.0;  // already past on the agent's clock
  PlanOutcome o = loop.agent->solve(*request);
  EXPECT_FALSE(o.result.usable());
  EXPECT_TRUE(o.hit_deadline);
  EXPECT_TRUE(o.result.stopped_at_deadline) << o.result.message;
  EXPECT_LE(o.iterations, 2 * o.attempts) << "each attempt stops at its first iteration";
  loop.agent->finish(std::move(o), loop.t);
  EXPECT_EQ(loop.agent->stats().deadline_stops, 1u);
}

TEST(PlanningAgent, PlansUnderItsOwnIdOrMalformedAreRefusedAndCounted) {
  Loop loop;
  core::SharedPlan own;
  own.agent_id = loop.agent->id();
  own.sequence = 1;
  own.knots.resize(3);
  for (int k = 0; k < 3; ++k) own.knots[k].t = 0.1 * k;
  EXPECT_EQ(loop.agent->receive(own), core::PlanRejection::kOwnPlan);
  core::SharedPlan nan = own;
  nan.agent_id = 7;
  nan.knots[1].p_W.x() = std::nan("");
  EXPECT_EQ(loop.agent->receive(nan), core::PlanRejection::kNonFinite);
  EXPECT_EQ(loop.agent->stats().plans_received, 2u);
  EXPECT_EQ(loop.agent->stats().plans_rejected, 2u);
}

TEST(PlanningAgent, InconsistentSettingsAreRefusedWithTheFieldNamed) {
  Loop loop;
  PlanningAgentSettings s = loop.config.agent;
  s.stall_fraction = 0.0;
  try {
    PlanningAgent a(loop.model, 1, s, plane_setup(loop.config, loop.model, 0).pattern->clone());
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stall_fraction"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wingswarm::agent
