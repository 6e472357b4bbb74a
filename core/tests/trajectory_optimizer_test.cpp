#include "wingswarm/core/trajectory_optimizer.hpp"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpIpoptData.hpp>
#include <coin/IpTNLP.hpp>
#include <coin/IpTimingStatistics.hpp>
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "test_support.hpp"
#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/kkt_ldl.hpp"
#include "wingswarm/core/trim.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::core {
namespace {

using testing::edge540;

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Fixture {
  FlightModel model{edge540()};
  TrimResult trim = trim_level_flight(model, 4.0);

  // Straight and level at 4 m/s from `from`, heading along x, goal 4 m ahead (one horizon).
  PlanningProblem straight_problem(const Eigen::Vector3d& from, double t0 = 0.0) const {
    PlanningProblem p;
    p.t0 = t0;
    p.x_start = trim.x;
    p.x_start.segment<3>(ix::kPx) = from;
    p.x_goal = trim.x;
    p.x_goal.segment<3>(ix::kPx) = from + Eigen::Vector3d(4.0, 0.0, 0.0);
    p.x_ref = trim.x;
    p.u_ref = trim.u;
    p.h_guess = 0.1;
    return p;
  }
};

SharedPlan straight_peer(AgentId id, double start, const Eigen::Vector3d& p0,
                         const Eigen::Vector3d& v) {
  SharedPlan plan;
  plan.agent_id = id;
  plan.start = start;
  for (int k = 0; k <= 12; ++k) {
    PlanKnot knot;
    knot.t = 0.1 * k;
    knot.p_W = p0 + v * knot.t;
    knot.v_W = v;
    plan.knots.push_back(knot);
  }
  return plan;
}

// Smallest distance between the plan and the peer, sampled every 1 ms.
double min_separation(const HermiteTrajectory& plan, const TrajectoryObstacleMap& map, AgentId peer,
                      double* at = nullptr) {
  double best = 1e9;
  for (double t = plan.start_time(); t <= plan.end_time() + 1e-12; t += 1e-3) {
    const double d = (plan.state(t).segment<3>(ix::kPx) - map.sample(peer, t)->p_W).norm();
    if (d < best) {
      best = d;
      if (at != nullptr) *at = t;
    }
  }
  return best;
}

class DerivativeCheck : public ::testing::TestWithParam<std::pair<CollisionForm, CollisionPairing>> {};

std::string derivative_check_name(
    const ::testing::TestParamInfo<std::pair<CollisionForm, CollisionPairing>>& param) {
  const std::string form = param.param.first == CollisionForm::kHalfSpace ? "HalfSpace" : "Sphere";
  return form + (param.param.second == CollisionPairing::kInterpolated ? "Interpolated" : "Window");
}

// Runs Ipopt's derivative checker (first and second order) on a 5-interval problem against `peer`
// and expects no error; returns the solve's result.
PlanResult check_derivatives(CollisionForm form, CollisionPairing pairing, const SharedPlan& peer) {
  Fixture f;
  TrajectoryObstacleMap map(1);
  map.update(peer);
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.collision_form = form;
  s.pairing = pairing;
  s.intervals = 5;  // fewer variables: the second-order check perturbs each one
  // The elastic final box's rows and slacks stay in, at a penalty of 1: the checker evaluates at
  // a randomly perturbed point (Ipopt's point_perturbation_radius), where slacks of several
  // metres at the default penalty make the objective so large that its finite differences lose
  // the digits the other terms' gradients are checked to.
  s.final_box_penalty = 1.0;
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("wingswarm_derivative_check_" + std::to_string(::getpid()) + ".txt"))
                              .string();
  s.ipopt_options = {{"derivative_test", "second-order"},
                     {"derivative_test_perturbation", "1e-7"},
                     {"derivative_test_tol", "1e-4"},
                     {"derivative_test_print_all", "no"},
                     {"output_file", out},
                     {"file_print_level", "4"},
                     {"max_iter", "1"}};
  TrajectoryOptimizer optimizer(f.model, s);
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  // Check at a point that is not trivially trimmed: a perturbed straight-line guess.
  HermiteTrajectory guess;
  {
    std::vector<StateVector> xs;
    std::vector<InputVector> us;
    std::vector<StateVector> fs;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> d(-1.0, 1.0);
    for (int k = 0; k <= s.intervals; ++k) {
      StateVector x = f.trim.x;
      x.segment<3>(ix::kPx) << 0.8 * k, 0.05 * d(rng), 2.0 + 0.05 * d(rng);
      for (int i = ix::kRoll; i < kNx; ++i) x(i) += 0.05 * d(rng);
      InputVector u = f.trim.u;
      for (int i = 0; i < kNu; ++i) u(i) += 0.05 * d(rng);
      xs.push_back(x);
      us.push_back(u);
      fs.push_back(f.model.f(x, u));
    }
    guess = HermiteTrajectory(0.0, 0.2, xs, us, fs);
  }
  p.initial_guess = &guess;
  p.obstacles = &map;
  const PlanResult r = optimizer.solve(p);
  EXPECT_GT(r.collision_constraints, 0);
  std::ifstream in(out);
  std::stringstream text;
  text << in.rdbuf();
  const std::string log = text.str();
  std::filesystem::remove(out);
  EXPECT_NE(log.find("Starting derivative checker for first derivatives"), std::string::npos);
  EXPECT_NE(log.find("Starting derivative checker for second derivatives"), std::string::npos);
  EXPECT_NE(log.find("No errors detected by derivative checker"), std::string::npos) << log.substr(0, 4000);
  return r;
}

TEST_P(DerivativeCheck, IpoptDerivativeCheckerFindsNoErrorInFirstAndSecondDerivatives) {
  check_derivatives(GetParam().first, GetParam().second,
                    straight_peer(2, 0.0, {4.0, 0.0, 2.3}, {-4.0, 0.0, 0.0}));
}

// A peer 0.5 m to the side (inside the 0.7 m separation), closing slowly: the early knots get
// recovery rows (an opening gap, quadratic in t_k = k h), the later ones the usual rows.
TEST(DerivativeCheckRecovery, RecoveryRowsHaveExactDerivativesInBothForms) {
  for (CollisionForm form : {CollisionForm::kHalfSpace, CollisionForm::kSphere}) {
    const PlanResult r = check_derivatives(form, CollisionPairing::kInterpolated,
                                           straight_peer(2, 0.0, {0.0, 0.5, 2.1}, {4.0, -0.3, 0.0}));
    EXPECT_EQ(r.recovering_peers, 1);
  }
}

INSTANTIATE_TEST_SUITE_P(
    CollisionForms, DerivativeCheck,
    ::testing::Values(std::make_pair(CollisionForm::kHalfSpace, CollisionPairing::kInterpolated),
                      std::make_pair(CollisionForm::kSphere, CollisionPairing::kInterpolated),
                      std::make_pair(CollisionForm::kHalfSpace, CollisionPairing::kWindow)),
    derivative_check_name);

TEST(TrajectoryOptimizer, SolvedPlanHasTinyDefectsAndMatchesFineIntegrationOfItsControls) {
  Fixture f;
  TrajectoryOptimizer optimizer(f.model, PlannerSettings::defaults(f.model.parameters()));
  // A level turn toward a goal one horizon ahead and to the left.
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.x_goal.segment<3>(ix::kPx) << 3.2, 1.6, 2.0;
  p.x_goal(ix::kYaw) = 0.9;
  const PlanResult r = optimizer.solve(p);
  ASSERT_TRUE(r.usable()) << to_string(r.status) << " " << r.message;
  EXPECT_LT(r.max_defect, 1e-6);
  // Integrate the plan's own controls (linear between knots) with fine RK4 from x_0.
  const HermiteTrajectory& plan = r.plan;
  StateVector x = plan.knot_states().front();
  double worst = 0.0;
  const double dt = 1e-4;
  for (double t = plan.start_time(); t < plan.end_time() - 1e-12; t += dt) {
    const double step = std::min(dt, plan.end_time() - t);
    // Input at the midpoint of the step (the plan's inputs are linear in time).
    x = rk4_step(f.model, x, plan.input(t + 0.5 * step), step);
    worst = std::max(worst, (x.segment<3>(ix::kPx) - plan.state(t + step).segment<3>(ix::kPx)).norm());
  }
  EXPECT_LT(worst, 0.05);
  std::printf("  turn plan: %d iterations, h = %.4f s, max defect %.2e, RK4 deviation %.4f m\n",
              r.iterations, plan.time_step(), r.max_defect, worst);
  // The goal box holds.
  const StateVector& xn = plan.knot_states().back();
  EXPECT_LT((xn.segment<3>(ix::kPx) - p.x_goal.segment<3>(ix::kPx)).cwiseAbs().maxCoeff(), 0.2 + 1e-6);
}

struct Encounter {
  const char* name;
  Eigen::Vector3d peer_start;
  Eigen::Vector3d peer_velocity;
};

class EncounterTest : public ::testing::TestWithParam<Encounter> {};

TEST_P(EncounterTest, ConstraintKeepsSeparationAtAndBetweenKnotsWhereTheFreePlanWouldConflict) {
  Fixture f;
  const Encounter e = GetParam();
  PlannerSettings settings = PlannerSettings::defaults(f.model.parameters());
  settings.cpu_time_budget = 60.0;  // behaviour, not speed: sanitizer builds are slower
  TrajectoryObstacleMap map(1);
  ASSERT_EQ(map.update(straight_peer(2, 0.0, e.peer_start, e.peer_velocity)), PlanRejection::kAccepted);
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});

  // Without the peer: the plan runs through the conflict.
  TrajectoryOptimizer free_optimizer(f.model, settings);
  const PlanResult free = free_optimizer.solve(p);
  ASSERT_TRUE(free.usable()) << to_string(free.status);
  const double free_sep = min_separation(free.plan, map, 2);
  EXPECT_LT(free_sep, settings.separation) << "test premise: the encounter is a conflict";

  TrajectoryOptimizer optimizer(f.model, settings);
  p.obstacles = &map;
  const PlanResult r = optimizer.solve(p);
  ASSERT_TRUE(r.usable()) << e.name << ": " << to_string(r.status) << " " << r.message;
  EXPECT_EQ(r.peers_considered, 1);
  EXPECT_LT(r.max_defect, 1e-6);
  for (int k = 0; k <= r.plan.intervals(); ++k) {
    const double tk = r.plan.knot_time(k);
    EXPECT_GE((r.plan.knot_states()[k].segment<3>(ix::kPx) - map.sample(2, tk)->p_W).norm(),
              settings.separation - 1e-6);
  }
  double at = 0.0;
  const double sep = min_separation(r.plan, map, 2, &at);
  EXPECT_GE(sep, settings.separation - 1e-6) << "between knots, at t = " << at;
  std::printf("  %s: free plan passes %.3f m from the peer; constrained plan %.3f m (%d its, %.1f ms)\n",
              e.name, free_sep, sep, r.iterations, 1e3 * r.solve_time);
}

INSTANTIATE_TEST_SUITE_P(
    HeadOnAndCrossing, EncounterTest,
    ::testing::Values(Encounter{"head-on, 0.5 m above", {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0}},
                      Encounter{"crossing from the right", {2.0, -2.0, 2.1}, {0.0, 4.0, 0.0}}),
    [](const ::testing::TestParamInfo<Encounter>& param) {
      return param.index == 0 ? std::string("HeadOn") : std::string("Crossing");
    });

TEST(TrajectoryOptimizer, OurFactorizationAndMumpsFindTheSamePlanThroughAnEncounter) {
  // The same problems (a cold solve, then warm replans with multipliers) with each linear solver:
  // the same local optimum to the solver's tolerance, in a similar number of iterations.
  Fixture f;
  TrajectoryObstacleMap map(1);
  ASSERT_EQ(map.update(straight_peer(2, 0.0, {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0})), PlanRejection::kAccepted);
  std::vector<PlanResult> results[2];
  for (const LinearSolver solver : {LinearSolver::kStructured, LinearSolver::kMumps}) {
    PlannerSettings settings = PlannerSettings::defaults(f.model.parameters());
    settings.cpu_time_budget = 60.0;
    settings.linear_solver = solver;
    TrajectoryOptimizer optimizer(f.model, settings);
    PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
    p.obstacles = &map;
    HermiteTrajectory previous;
    WarmStart warm;
    for (int i = 0; i < 4; ++i) {
      p.t0 = 0.2 * i;
      if (!previous.empty()) {
        p.x_start = previous.state(p.t0);
        p.initial_guess = &previous;
        p.warm_start = &warm;
        p.multiplier_shift = 0.2;
      }
      const PlanResult r = optimizer.solve(p);
      ASSERT_TRUE(r.usable()) << to_string(r.status) << " " << r.message;
      results[solver == LinearSolver::kMumps ? 1 : 0].push_back(r);
      previous = r.plan;
      warm = r.warm_start;
    }
  }
  for (std::size_t i = 0; i < results[0].size(); ++i) {
    const PlanResult& ours = results[0][i];
    const PlanResult& mumps = results[1][i];
    EXPECT_NEAR(ours.cost, mumps.cost, 1e-3 * std::abs(mumps.cost)) << "solve " << i;
    EXPECT_NEAR(ours.plan.time_step(), mumps.plan.time_step(), 1e-3) << "solve " << i;
    double worst = 0.0;
    for (int k = 0; k <= ours.plan.intervals(); ++k) {
      worst = std::max(worst, (ours.plan.knot_states()[k].segment<3>(ix::kPx) -
                               mumps.plan.knot_states()[k].segment<3>(ix::kPx)).norm());
    }
    EXPECT_LT(worst, 0.01) << "solve " << i;
    EXPECT_LE(std::abs(ours.iterations - mumps.iterations), 2 + mumps.iterations / 4) << "solve " << i;
    std::printf("  solve %zu: ours %d iterations, MUMPS %d; knots at most %.2e m apart\n", i,
                ours.iterations, mumps.iterations, worst);
  }
}

// min sum (x_i - i)^2 subject to sum x_i = 1: a few Newton steps through Ipopt's timed tasks.
class QuadraticNlp : public Ipopt::TNLP {
 public:
  static constexpr int kN = 50;
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = kN;
    m = 1;
    nnz_jac = kN;
    nnz_h = kN;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    for (int i = 0; i < n; ++i) {
      xl[i] = -1e3;
      xu[i] = 1e3;
    }
    gl[0] = gu[0] = 1.0;
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) x[i] = 0.0;
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = 0.0;
    for (int i = 0; i < n; ++i) f += (x[i] - i) * (x[i] - i);
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    for (int i = 0; i < n; ++i) g[i] = 2.0 * (x[i] - i);
    return true;
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    g[0] = 0.0;
    for (int i = 0; i < n; ++i) g[0] += x[i];
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* row, Ipopt::Index* col, Ipopt::Number* v) override {
    for (int i = 0; i < n; ++i) {
      if (v == nullptr) {
        row[i] = 0;
        col[i] = i;
      } else {
        v[i] = 1.0;
      }
    }
    return true;
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Number obj, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* row, Ipopt::Index* col,
              Ipopt::Number* v) override {
    for (int i = 0; i < n; ++i) {
      if (v == nullptr) {
        row[i] = col[i] = i;
      } else {
        v[i] = 2.0 * obj;
      }
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution.assign(x, x + n);
  }
  std::vector<double> solution;
};

TEST(TrajectoryOptimizer, IpoptsCpuClockFollowsTheThreadsCpuTimeWithinAMillisecond) {
  // Our Ipopt::CpuTime (trajectory_optimizer.cpp) is the one the dynamic linker hands to
  // libipopt's calls.
  EXPECT_EQ(dlsym(RTLD_DEFAULT, "_ZN5Ipopt7CpuTimeEv"), reinterpret_cast<void*>(&Ipopt::CpuTime));
  const auto thread_cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  // Spin for 30 ms of this thread's CPU time, reading the clock all along: it never decreases,
  // never runs ahead of the thread's CPU time, and never lags it by more than the millisecond of
  // staleness plus the clocks' resolutions.
  double previous = Ipopt::CpuTime();
  const double start = thread_cpu();
  double max_lag = 0.0;
  long reads = 0;
  for (double now = start; now - start < 0.03; now = thread_cpu()) {
    const double c = Ipopt::CpuTime();
    ++reads;
    EXPECT_GE(c, previous);
    EXPECT_LE(c, thread_cpu() + 1e-5);
    max_lag = std::max(max_lag, now - c);
    previous = c;
  }
  EXPECT_GT(reads, 100);
  EXPECT_LT(max_lag, 3e-3);
  EXPECT_GE(Ipopt::CpuTime(), start + 0.025);
  // Another thread's clock starts from its own CPU time, not this one's.
  double other = -1.0;
  std::thread([&other] { other = Ipopt::CpuTime(); }).join();
  EXPECT_GE(other, 0.0);
  EXPECT_LT(other, 0.02);
}

TEST(TrajectoryOptimizer, IpoptsTimersReadNoSystemTimeAndStillCountWallClockTime) {
  // Our Ipopt::SysTime (trajectory_optimizer.cpp) is the one the dynamic linker hands to
  // libipopt's calls.
  EXPECT_EQ(dlsym(RTLD_DEFAULT, "_ZN5Ipopt7SysTimeEv"), reinterpret_cast<void*>(&Ipopt::SysTime));
  EXPECT_EQ(Ipopt::SysTime(), 0.0);
  for (const LinearSolver solver : {LinearSolver::kStructured, LinearSolver::kMumps}) {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    app->Options()->SetIntegerValue("print_level", 0);
    app->Options()->SetStringValue("sb", "yes");
    if (solver == LinearSolver::kStructured) {
      kkt_ldl::register_with_ipopt();
      app->Options()->SetStringValue("linear_solver", "ma27");
      app->Options()->SetStringValue("linear_system_scaling", "none");
    } else {
      app->Options()->SetStringValue("linear_solver", "mumps");
    }
    ASSERT_EQ(app->Initialize(), Ipopt::Solve_Succeeded);
    Ipopt::SmartPtr<QuadraticNlp> nlp = new QuadraticNlp();
    ASSERT_EQ(app->OptimizeTNLP(nlp), Ipopt::Solve_Succeeded);
    // The solution: x_i = i + (1 - sum i) / n.
    const double shift = (1.0 - 0.5 * QuadraticNlp::kN * (QuadraticNlp::kN - 1)) / QuadraticNlp::kN;
    for (int i = 0; i < QuadraticNlp::kN; ++i) EXPECT_NEAR(nlp->solution[i], i + shift, 1e-6);
    const Ipopt::TimedTask& overall = app->IpoptDataObject()->TimingStats().OverallAlgorithm();
    EXPECT_EQ(overall.TotalSysTime(), 0.0);
    EXPECT_GT(overall.TotalWallclockTime(), 0.0);
  }
}

TEST(TrajectoryOptimizer, AGoalOutOfReachIsInfeasibleAtOnceWithAHardBoxAndApproachedWithAnElasticOne) {
  Fixture f;
  PlannerSettings hard = PlannerSettings::defaults(f.model.parameters());
  hard.final_box_penalty = 0.0;
  TrajectoryOptimizer optimizer(f.model, hard, now_seconds);
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.x_goal.segment<3>(ix::kPx) << 60.0, 0.0, 2.0;
  const double t0 = now_seconds();
  const PlanResult r = optimizer.solve(p);
  EXPECT_EQ(r.status, SolveStatus::kInfeasible);
  EXPECT_TRUE(r.plan.empty());
  EXPECT_NE(r.message.find("out of reach"), std::string::npos);
  EXPECT_LT(now_seconds() - t0, 0.1);

  // The elastic box: a plan toward the goal that ends as far along as it can, outside the box.
  PlannerSettings elastic = PlannerSettings::defaults(f.model.parameters());
  elastic.cpu_time_budget = 60.0;
  TrajectoryOptimizer toward(f.model, elastic);
  const PlanResult e = toward.solve(p);
  ASSERT_TRUE(e.usable()) << to_string(e.status) << " " << e.message;
  const double end_x = e.plan.knot_states().back()(ix::kPx);
  EXPECT_GT(end_x, 4.0) << "it heads for the goal";
  EXPECT_NEAR(e.final_box_excess, 60.0 - end_x - elastic.final_box(ix::kPx), 1e-6);
  EXPECT_GT(e.final_box_excess, 1.0);
}

// The elastic box is exact: where the hard box can be met, both give the same plan (to the
// optimum without peers; with a head-on peer, whose concave rows Ipopt stops at its acceptable
// level, to the same cost).
TEST(TrajectoryOptimizer, AnElasticFinalBoxThatCanBeMetGivesTheHardBoxsPlan) {
  Fixture f;
  PlannerSettings hard = PlannerSettings::defaults(f.model.parameters());
  hard.cpu_time_budget = 60.0;
  hard.final_box_penalty = 0.0;
  PlannerSettings elastic = hard;
  elastic.final_box_penalty = 1000.0;
  for (PlannerSettings* s : {&hard, &elastic}) {
    s->tolerance = 1e-8;
    s->acceptable_tolerance = 1e-8;
  }
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  {
    TrajectoryOptimizer a(f.model, hard), b(f.model, elastic);
    const PlanResult ra = a.solve(p), rb = b.solve(p);
    ASSERT_EQ(ra.status, SolveStatus::kSolved);
    ASSERT_EQ(rb.status, SolveStatus::kSolved);
    EXPECT_LT(rb.final_box_excess, 1e-6);
    EXPECT_NEAR(ra.plan.time_step(), rb.plan.time_step(), 1e-5);
    for (std::size_t k = 0; k < ra.plan.knot_states().size(); ++k) {
      EXPECT_LT((ra.plan.knot_states()[k] - rb.plan.knot_states()[k]).norm(), 1e-4) << k;
    }
  }
  TrajectoryObstacleMap map(1);
  map.update(straight_peer(2, 0.0, {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0}));  // head-on, above
  p.obstacles = &map;
  hard.tolerance = elastic.tolerance = 1e-5;
  hard.acceptable_tolerance = elastic.acceptable_tolerance = 5e-2;
  TrajectoryOptimizer a(f.model, hard), b(f.model, elastic);
  const PlanResult ra = a.solve(p), rb = b.solve(p);
  ASSERT_TRUE(ra.usable() && rb.usable()) << to_string(ra.status) << " " << to_string(rb.status);
  EXPECT_LT(rb.final_box_excess, 1e-6);
  EXPECT_NEAR(ra.cost, rb.cost, 0.01 * ra.cost);
}

// A plane at 4 m/s just past the fence's bound, heading out (thrown badly, or blown there): no
// plan has its next knot back inside, so hard bounds leave it none; elastic ones near the start
// give the plan that turns back in, as little outside as it can.
TEST(TrajectoryOptimizer, APlaneJustPastAPositionBoundGetsAPlanBackInsideFromElasticBounds) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;
  s.x_max(ix::kPx) = 3.65;
  s.x_min(ix::kPx) = -3.65;
  s.h_min = 0.04;  // as the swarm's (agent::SwarmConfig): a plan at least 0.4 s long
  PlanningProblem p = f.straight_problem({3.7, 0.0, 2.0});
  p.x_goal.segment<3>(ix::kPx) << 2.0, 1.5, 2.0;  // back inside, to the left
  p.x_goal(ix::kYaw) = 3.0;
  PlannerSettings hard = s;
  hard.position_bound_penalty = 0.0;
  TrajectoryOptimizer rigid(f.model, hard), elastic(f.model, s);
  EXPECT_FALSE(rigid.solve(p).usable());
  const PlanResult r = elastic.solve(p);
  ASSERT_TRUE(r.usable()) << to_string(r.status) << " " << r.message;
  EXPECT_GT(r.bound_excess, 0.05);
  EXPECT_LT(r.bound_excess, 1.5) << "it turns back, it does not fly on";
  EXPECT_GT(r.plan.knot_states().back()(ix::kYaw), 0.2) << "turning back in";
  // Away from the bounds nothing is elastic: the same problem at the centre has no excess.
  const PlanResult centre = elastic.solve(f.straight_problem({0.0, 0.0, 2.0}));
  ASSERT_TRUE(centre.usable());
  EXPECT_EQ(centre.bound_excess, 0.0);
}

// A peer parked on the goal: the hard box has no plan at all; the elastic one keeps the
// separation from it and ends short of the goal.
TEST(TrajectoryOptimizer, APeerParkedOnTheGoalLeavesTheElasticBoxAPlanThatKeepsItsDistance) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;
  TrajectoryOptimizer optimizer(f.model, s);
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  TrajectoryObstacleMap blocking(1);
  blocking.update(straight_peer(3, 0.0, {4.0, 0.0, 2.0}, {0.0, 0.0, 0.0}));
  p.obstacles = &blocking;
  const PlanResult r = optimizer.solve(p);
  ASSERT_TRUE(r.usable()) << to_string(r.status) << " " << r.message;
  EXPECT_GT(r.final_box_excess, 0.3);
  for (double t = 0.0; t <= r.plan.end_time(); t += 1e-3) {
    EXPECT_GT(blocking.clearance(r.plan.state(t).segment<3>(ix::kPx), t), s.separation - 1e-3) << t;
  }
}

// A head-on peer whose plan is old (its next plans lost, or the peer gone): the plan keeps
// the separation plus the map's stale margin from it, where a fresh plan of the peer needs only
// the separation.
TEST(TrajectoryOptimizer, AStalePeerIsKeptFurtherAwayByItsMargin) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;
  TrajectoryOptimizer optimizer(f.model, s);
  double separation[2] = {0.0, 0.0};
  double margin = 0.0;
  for (int stale = 0; stale < 2; ++stale) {
    TrajectoryObstacleMap map(1);
    SharedPlan peer = straight_peer(2, 0.0, {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0});  // head-on, above
    peer.stamp = stale ? -0.55 : 0.0;  // published 0.55 s before the plan starts
    ASSERT_EQ(map.update(peer), PlanRejection::kAccepted);
    map.prune(0.0);
    if (stale) margin = map.margin(2);
    PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
    p.obstacles = &map;
    const PlanResult r = optimizer.solve(p);
    ASSERT_TRUE(r.usable()) << "stale " << stale << ": " << to_string(r.status) << " " << r.message;
    separation[stale] = min_separation(r.plan, map, 2);
  }
  ASSERT_GT(margin, 0.05);
  EXPECT_GE(separation[0], s.separation - 0.02);
  EXPECT_GE(separation[1], s.separation + margin - 0.02);
  EXPECT_GT(separation[1] - separation[0], 0.5 * margin) << "a fresh peer needs no margin";
}

TEST(TrajectoryOptimizer, ImpossibleSeparationGivesAClearStatusAndNeverANaNPlan) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.separation_recovery_acceleration = 0.0;  // no recovery: refused at once
  TrajectoryOptimizer optimizer(f.model, s);
  TrajectoryObstacleMap map(1);
  // The peer flies exactly our path, at our position, at our speed: no plan can start.
  map.update(straight_peer(2, 0.0, {0.0, 0.0, 2.0}, {4.0, 0.0, 0.0}));
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.obstacles = &map;
  PlanResult r = optimizer.solve(p);
  EXPECT_EQ(r.status, SolveStatus::kInfeasible);
  EXPECT_EQ(r.iterations, 0) << "answered before Ipopt runs";
  EXPECT_TRUE(r.plan.empty());
  EXPECT_NE(r.message.find("peer 2"), std::string::npos) << r.message;

  // A peer that blocks the goal box instead: Ipopt itself must give up within its budget, with a
  // status and no plan.
  TrajectoryObstacleMap blocking(1);
  blocking.update(straight_peer(3, 0.0, {4.0, 0.0, 2.0}, {0.0, 0.0, 0.0}));
  s.max_iterations = 60;
  s.cpu_time_budget = 60.0;
  TrajectoryOptimizer bounded(f.model, s);
  p.obstacles = &blocking;
  r = bounded.solve(p);
  EXPECT_TRUE(r.status == SolveStatus::kInfeasible || r.status == SolveStatus::kBudgetExceeded)
      << to_string(r.status);
  EXPECT_LE(r.iterations, 60);
  EXPECT_TRUE(r.plan.empty());
  EXPECT_FALSE(r.message.empty());
}

// A peer already inside the separation (its plan came late, or both planes' solves failed): the
// plan must open the gap, never keep closing it, and say that it recovers.
TEST(TrajectoryOptimizer, APeerInsideTheSeparationGetsAPlanThatOpensTheGap) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;  // behaviour, not speed: sanitizer builds are slower
  TrajectoryObstacleMap map(1);
  // 0.45 m to the left and 0.1 m above, converging at 0.3 m/s.
  map.update(straight_peer(2, 0.0, {0.0, 0.45, 2.1}, {4.0, -0.3, 0.0}));
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.obstacles = &map;
  TrajectoryOptimizer optimizer(f.model, s);
  const PlanResult r = optimizer.solve(p);
  ASSERT_TRUE(r.usable()) << to_string(r.status) << " " << r.message;
  EXPECT_EQ(r.recovering_peers, 1);
  EXPECT_GE(r.min_clearance_margin, -1e-6);
  const double gap0 = (p.x_start.segment<3>(ix::kPx) - map.sample(2, 0.0)->p_W).norm();
  const double slack = s.initial_box.head<3>().norm();
  const double a = s.separation_recovery_acceleration;
  double closest = 1e9;
  for (int k = 1; k <= r.plan.intervals(); ++k) {
    const double t = r.plan.knot_time(k);
    const double gap = (r.plan.knot_states()[k].segment<3>(ix::kPx) - map.sample(2, t)->p_W).norm();
    // Sphere rows (a cold solve): at least the asked-for opening, capped by the separation.
    const double closing = 0.3 * 0.45 / std::hypot(0.45, 0.1);  // the start's closing speed
    EXPECT_GE(gap, std::min(s.separation, gap0 - slack - closing * t + 0.5 * a * t * t) - 1e-6)
        << "knot " << k;
    closest = std::min(closest, gap);
  }
  const double t_end = r.plan.end_time();
  const double gap_end =
      (r.plan.knot_states().back().segment<3>(ix::kPx) - map.sample(2, t_end)->p_W).norm();
  EXPECT_GE(gap_end, s.separation) << "the gap is open again by the end of the horizon";
  std::printf("  peer %.3f m away at the start: closest knot %.3f m, %.3f m at the end (%d its)\n",
              gap0, closest, gap_end, r.iterations);

  // Without recovery the same problem is refused at once.
  s.separation_recovery_acceleration = 0.0;
  TrajectoryOptimizer refusing(f.model, s);
  const PlanResult no = refusing.solve(p);
  EXPECT_EQ(no.status, SolveStatus::kInfeasible);
  EXPECT_NE(no.message.find("peer 2"), std::string::npos) << no.message;
}

TEST(TrajectoryOptimizer, AProblemsOwnIterationLimitOverridesTheSettingsForThatSolveOnly) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;  // behaviour, not speed: sanitizer builds are slower
  TrajectoryOptimizer optimizer(f.model, s);
  TrajectoryObstacleMap map(1);
  map.update(straight_peer(2, 0.0, {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0}));  // head-on, 0.5 m above
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.obstacles = &map;
  p.max_iterations = 4;
  PlanResult r = optimizer.solve(p);
  EXPECT_EQ(r.status, SolveStatus::kBudgetExceeded) << to_string(r.status);
  EXPECT_LE(r.iterations, 4);
  EXPECT_TRUE(r.plan.empty());
  p.max_iterations = 0;  // the settings' limit again
  r = optimizer.solve(p);
  EXPECT_TRUE(r.usable()) << to_string(r.status);
  EXPECT_GT(r.iterations, 4);
  p.max_iterations = -1;
  r = optimizer.solve(p);
  EXPECT_EQ(r.status, SolveStatus::kFailed);
  EXPECT_NE(r.message.find("max_iterations"), std::string::npos) << r.message;
}

// The stall test gives up on a solve that is not getting feasible, early, and only then.
TEST(TrajectoryOptimizer, AStallingSolveGivesWayAtItsCheckAndAConvergingOneDoesNot) {
  Fixture f;
  PlannerSettings s = PlannerSettings::defaults(f.model.parameters());
  s.cpu_time_budget = 60.0;  // behaviour, not speed: sanitizer builds are slower
  s.final_box_penalty = 0.0;  // the hard box, which a peer can make infeasible
  TrajectoryOptimizer optimizer(f.model, s);
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});

  // A peer parked in the goal box: no plan exists, and without the test Ipopt takes long to say so.
  TrajectoryObstacleMap blocking(1);
  blocking.update(straight_peer(3, 0.0, {4.0, 0.0, 2.0}, {0.0, 0.0, 0.0}));
  p.obstacles = &blocking;
  const PlanResult full = optimizer.solve(p);
  EXPECT_FALSE(full.usable());
  p.stall_iterations = 10;
  const PlanResult stalled = optimizer.solve(p);
  EXPECT_EQ(stalled.status, SolveStatus::kBudgetExceeded) << to_string(stalled.status);
  EXPECT_EQ(stalled.iterations, 10);
  EXPECT_TRUE(stalled.plan.empty());
  EXPECT_NE(stalled.message.find("stalled"), std::string::npos) << stalled.message;
  EXPECT_GT(full.iterations, 2 * stalled.iterations) << "the test saves the iterations it is for";

  // A head-on encounter that has a plan removes most of its infeasibility well before then.
  TrajectoryObstacleMap head_on(1);
  head_on.update(straight_peer(2, 0.0, {4.0, 0.0, 2.5}, {-4.0, 0.0, 0.0}));
  p.obstacles = &head_on;
  p.stall_iterations = 0;
  const PlanResult plain = optimizer.solve(p);
  ASSERT_TRUE(plain.usable()) << to_string(plain.status);
  ASSERT_GT(plain.iterations, 10);
  p.stall_iterations = 10;
  const PlanResult checked = optimizer.solve(p);
  EXPECT_TRUE(checked.usable()) << to_string(checked.status) << " " << checked.message;
  EXPECT_EQ(checked.iterations, plain.iterations) << "the check does not change the solve";

  p.stall_fraction = 0.0;
  EXPECT_EQ(optimizer.solve(p).status, SolveStatus::kFailed);
  p.stall_fraction = 0.1;
  p.stall_iterations = -1;
  const PlanResult bad = optimizer.solve(p);
  EXPECT_EQ(bad.status, SolveStatus::kFailed);
  EXPECT_NE(bad.message.find("stall_iterations"), std::string::npos) << bad.message;
}

TEST(TrajectoryOptimizer, SettingsFileSetsChoicesAndNamesABadOne) {
  Fixture f;
  const auto dir = std::filesystem::temp_directory_path();
  const std::string good = (dir / ("wingswarm_planner_" + std::to_string(::getpid()) + ".yaml")).string();
  EXPECT_EQ(PlannerSettings::defaults(f.model.parameters()).linear_solver, LinearSolver::kStructured);
  std::ofstream(good) << "intervals: 12\npairing: window\npairing_window: 0.3\ncollision_form: sphere\n"
                         "linear_solver: mumps\n";
  const PlannerSettings s = load_planner_settings(good, f.model.parameters());
  EXPECT_EQ(s.linear_solver, LinearSolver::kMumps);
  EXPECT_EQ(s.intervals, 12);
  EXPECT_EQ(s.pairing, CollisionPairing::kWindow);
  EXPECT_DOUBLE_EQ(s.pairing_window, 0.3);
  EXPECT_EQ(s.collision_form, CollisionForm::kSphere);
  std::ofstream(good) << "h_min: 0.3\nh_max: 0.2\n";
  try {
    load_planner_settings(good, f.model.parameters());
    ADD_FAILURE() << "h_min above h_max was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("need 0 < h_min <= h_max"), std::string::npos) << e.what();
  }
  std::ofstream(good) << "pairing: nearest\n";
  try {
    load_planner_settings(good, f.model.parameters());
    ADD_FAILURE() << "a bad pairing was accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(good), std::string::npos) << what;
    EXPECT_NE(what.find("pairing must be one of interpolated, window"), std::string::npos) << what;
    EXPECT_NE(what.find("nearest"), std::string::npos) << what;
  }
  std::filesystem::remove(good);
}

TEST(TrajectoryOptimizer, NonFiniteProblemFailsCleanly) {
  Fixture f;
  TrajectoryOptimizer optimizer(f.model, PlannerSettings::defaults(f.model.parameters()));
  PlanningProblem p = f.straight_problem({0.0, 0.0, 2.0});
  p.x_start(ix::kVx) = std::nan("");
  const PlanResult r = optimizer.solve(p);
  EXPECT_EQ(r.status, SolveStatus::kFailed);
  EXPECT_TRUE(r.plan.empty());
}

// A receding-horizon sequence: a 3 m circle at 4 m/s, replanned every 0.2 s toward the point one
// horizon ahead, each plan starting where the previous one is at the switch time.
int receding_horizon_iterations(const Fixture& f, bool warm_starts, int steps) {
  TrajectoryOptimizer optimizer(f.model, PlannerSettings::defaults(f.model.parameters()));
  HermiteTrajectory previous;
  WarmStart warm;
  StateVector start = f.trim.x;
  start.segment<3>(ix::kPx) << 0.0, -3.0, 2.0;
  int total = 0;
  for (int i = 0; i <= steps; ++i) {
    const double t0 = 0.2 * i;
    PlanningProblem p;
    p.t0 = t0;
    p.x_start = start;
    const double angle = (t0 + 1.0) * 4.0 / 3.0;
    p.x_goal = f.trim.x;
    p.x_goal.segment<3>(ix::kPx) << 3.0 * std::sin(angle), -3.0 * std::cos(angle), 2.0;
    p.x_goal(ix::kYaw) = angle;
    p.x_ref = f.trim.x;
    p.u_ref = f.trim.u;
    if (warm_starts && i > 0) {
      p.initial_guess = &previous;
      p.warm_start = &warm;
      p.multiplier_shift = 0.2;
    }
    const PlanResult r = optimizer.solve(p);
    EXPECT_TRUE(r.usable()) << "step " << i << ": " << to_string(r.status);
    if (!r.usable()) return 1 << 20;
    EXPECT_LT(r.max_defect, 1e-6);
    if (i > 0) total += r.iterations;  // the first solve is cold either way
    previous = r.plan;
    warm = r.warm_start;
    start = previous.state(t0 + 0.2);
  }
  return total;
}

TEST(TrajectoryOptimizer, WarmStartFromTheShiftedPlanAndMultipliersNeedsFewerIterations) {
  Fixture f;
  const int cold = receding_horizon_iterations(f, false, 9);
  const int warm = receding_horizon_iterations(f, true, 9);
  EXPECT_LT(warm, cold);
  std::printf("  9 receding-horizon solves: %d iterations cold, %d warm\n", cold, warm);
}

}  // namespace
}  // namespace wingswarm::core
