#include "wingswarm/core/tvlqr.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <numbers>
#include <random>

#include "test_support.hpp"
#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::core {
namespace {

using testing::edge540;

// A plan flown open loop from a trimmed state with the trim input: knots every h, rates from f.
HermiteTrajectory trimmed_plan(const FlightModel& model, const TrimResult& trim, double h,
                               int intervals) {
  std::vector<StateVector> xs, xdots;
  std::vector<InputVector> us;
  StateVector x = trim.x;
  x(ix::kPz) = 2.0;
  for (int k = 0; k <= intervals; ++k) {
    xs.push_back(x);
    us.push_back(trim.u);
    xdots.push_back(model.f(x, trim.u));
    x = rk4_integrate(model, x, trim.u, h, 1e-3);
  }
  return HermiteTrajectory(0.0, h, xs, us, xdots);
}

// Closed loop at 50 Hz (input held), plant integrated with RK4 at 2 ms.
StateVector fly(const FlightModel& model, const TvlqrPolicy* policy, const InputVector& u_open,
                StateVector x, double duration, double* max_position_error = nullptr) {
  const AircraftParameters& p = model.parameters();
  for (double t = 0.0; t < duration - 1e-9; t += 0.02) {
    InputVector u = policy != nullptr ? policy->control(t, x) : u_open;
    for (int i = 0; i < 3; ++i) u(i) = std::clamp(u(i), -p.surface_rate_limit, p.surface_rate_limit);
    u(iu::kThrottle) = std::clamp(u(iu::kThrottle), 0.0, 1.0);
    x = rk4_integrate(model, x, u, 0.02, 2e-3);
    if (max_position_error != nullptr && policy != nullptr) {
      const double e = (x - policy->plan().state(t + 0.02)).head<3>().norm();
      *max_position_error = std::max(*max_position_error, e);
    }
  }
  return x;
}

TEST(Tvlqr, ZeroOrderHoldOfADoubleIntegratorMatchesTheClosedForm) {
  // Position 0 driven by velocity 10, velocity driven by input 0: p' = v, v' = u.
  StateMatrix a = StateMatrix::Zero();
  InputMatrix b = InputMatrix::Zero();
  a(0, 10) = 1.0;
  b(10, 0) = 1.0;
  const double dt = 0.02;
  StateMatrix ad;
  InputMatrix bd;
  discretize_zoh(a, b, dt, &ad, &bd);
  EXPECT_NEAR(ad(0, 10), dt, 1e-14);
  EXPECT_NEAR(ad(0, 0), 1.0, 1e-14);
  EXPECT_NEAR(bd(0, 0), 0.5 * dt * dt, 1e-14);
  EXPECT_NEAR(bd(10, 0), dt, 1e-14);
  EXPECT_NEAR((ad - StateMatrix::Identity()).cwiseAbs().sum(), dt, 1e-13);
}

TEST(Tvlqr, RiccatiGainsMatchTheBatchLeastSquaresSolutionOfFiniteHorizonLqr) {
  // GIVEN a random time-varying linear system (seeded) and the reference weights
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int n = 12;
  std::vector<StateMatrix> a(n);
  std::vector<InputMatrix> b(n);
  for (int k = 0; k < n; ++k) {
    a[k] = StateMatrix::Identity() + 0.05 * StateMatrix::NullaryExpr([&] { return n01(rng); });
    b[k] = 0.1 * InputMatrix::NullaryExpr([&] { return n01(rng); });
  }
  const TvlqrWeights w = TvlqrWeights::reference();
  const StateMatrix q = w.q.asDiagonal().toDenseMatrix();
  const Eigen::Matrix<double, kNu, kNu> r = w.r.asDiagonal().toDenseMatrix();
  const StateMatrix qf = w.q_final.asDiagonal().toDenseMatrix();

  // WHEN the recursion runs, and independently the whole-horizon quadratic program is solved:
  // X = Phi x0 + Gamma U, min X' Qbar X + U' Rbar U  =>  U = -(G' Q G + R)^-1 G' Q Phi x0.
  const RiccatiSolution sol = solve_discrete_riccati(a, b, q, r, qf);
  const int nx = kNx, nu = kNu;
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(nx * (n + 1), nx);
  Eigen::MatrixXd gamma = Eigen::MatrixXd::Zero(nx * (n + 1), nu * n);
  phi.topRows(nx).setIdentity();
  for (int k = 0; k < n; ++k) {
    phi.middleRows((k + 1) * nx, nx) = a[k] * phi.middleRows(k * nx, nx);
    gamma.middleRows((k + 1) * nx, nx) = a[k] * gamma.middleRows(k * nx, nx);
    gamma.block((k + 1) * nx, k * nu, nx, nu) = b[k];
  }
  Eigen::MatrixXd qbar = Eigen::MatrixXd::Zero(nx * (n + 1), nx * (n + 1));
  for (int k = 0; k < n; ++k) qbar.block(k * nx, k * nx, nx, nx) = q;
  qbar.block(n * nx, n * nx, nx, nx) = qf;
  Eigen::MatrixXd rbar = Eigen::MatrixXd::Zero(nu * n, nu * n);
  for (int k = 0; k < n; ++k) rbar.block(k * nu, k * nu, nu, nu) = r;
  const Eigen::MatrixXd h = gamma.transpose() * qbar * gamma + rbar;
  const Eigen::MatrixXd m = h.ldlt().solve(gamma.transpose() * qbar * phi);  // U = -M x0

  // THEN K_0 is the first block row of M, and x0' S_0 x0 is the optimal cost.
  EXPECT_LT((sol.k[0] - m.topRows(nu)).cwiseAbs().maxCoeff(), 1e-8 * m.cwiseAbs().maxCoeff());
  const Eigen::MatrixXd cost = phi.transpose() * qbar * phi -
                               phi.transpose() * qbar * gamma * m;  // x0' (.) x0 at the optimum
  EXPECT_LT((sol.s[0] - cost).cwiseAbs().maxCoeff(), 1e-8 * cost.cwiseAbs().maxCoeff());
  EXPECT_EQ(sol.s[n], qf);
}

TEST(Tvlqr, PolicyOnThePlanReturnsThePlannedInputAndGainsAreFinite) {
  const FlightModel model(edge540());
  const TrimResult trim = trim_level_turn(model, 4.0, 3.0);
  ASSERT_TRUE(trim.converged);
  const HermiteTrajectory plan = trimmed_plan(model, trim, 0.1, 10);
  const TvlqrPolicy policy = TvlqrPolicy::design(model, plan, TvlqrWeights::reference(), 0.02);
  ASSERT_EQ(policy.grid_times().size(), 51u);
  EXPECT_DOUBLE_EQ(policy.grid_times().back(), plan.end_time());
  for (const GainMatrix& k : policy.gains()) EXPECT_TRUE(k.allFinite());
  for (double t : {0.0, 0.013, 0.5, 0.977}) {
    EXPECT_LT((policy.control(t, plan.state(t)) - plan.input(t)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Tvlqr, ClosedLoopTracksATrimmedTurnFromAPerturbedStartWhileOpenLoopDoesNot) {
  // GIVEN a 3 m radius left turn at 4 m/s, 2 s long, and a start 0.25 m off, rolled 0.15 rad,
  // 0.4 m/s slow
  const FlightModel model(edge540());
  const TrimResult trim = trim_level_turn(model, 4.0, 3.0);
  ASSERT_TRUE(trim.converged);
  const HermiteTrajectory plan = trimmed_plan(model, trim, 0.1, 20);
  const TvlqrPolicy policy = TvlqrPolicy::design(model, plan, TvlqrWeights::reference(), 0.02);
  StateVector x0 = plan.state(0.0);
  x0(ix::kPy) += 0.25;
  x0(ix::kPz) -= 0.1;
  x0(ix::kRoll) += 0.15;
  x0(ix::kVx) -= 0.4;
  const double e0 = (x0 - plan.state(0.0)).head<3>().norm();

  // WHEN flown closed loop and open loop for the plan's 2 s
  double worst = 0.0;
  const StateVector closed = fly(model, &policy, trim.u, x0, 2.0, &worst);
  const StateVector open = fly(model, nullptr, trim.u, x0, 2.0);

  // THEN the closed-loop position error shrinks well below the initial one, stays bounded and
  // finite, and the open loop ends further off
  ASSERT_TRUE(closed.allFinite());
  const double e_closed = (closed - plan.state(2.0)).head<3>().norm();
  const double e_open = (open - plan.state(2.0)).head<3>().norm();
  std::printf("  initial %.3f m, closed loop %.3f m (worst %.3f), open loop %.3f m\n", e0,
              e_closed, worst, e_open);
  EXPECT_LT(e_closed, 0.3 * e0);
  EXPECT_LT(worst, 2.0 * e0);
  EXPECT_GT(e_open, 2.0 * e_closed);
  EXPECT_LT(std::abs(tracking_error(closed, plan.state(2.0))(ix::kRoll)), 0.1);
}

TEST(Tvlqr, TrackingErrorWrapsRollAndYawButNotPitch) {
  StateVector x = StateVector::Zero(), xd = StateVector::Zero();
  x(ix::kYaw) = std::numbers::pi - 0.05;
  xd(ix::kYaw) = -std::numbers::pi + 0.05;
  x(ix::kRoll) = 2.0 * std::numbers::pi + 0.1;
  x(ix::kPitch) = 0.3;
  const StateVector e = tracking_error(x, xd);
  EXPECT_NEAR(e(ix::kYaw), -0.1, 1e-12);
  EXPECT_NEAR(e(ix::kRoll), 0.1, 1e-12);
  EXPECT_NEAR(e(ix::kPitch), 0.3, 1e-12);
}

TEST(Tvlqr, InvalidInputsThrowWithAClearMessage) {
  const FlightModel model(edge540());
  EXPECT_THROW(TvlqrPolicy::design(model, HermiteTrajectory{}, TvlqrWeights::reference(), 0.02),
               std::invalid_argument);
  TvlqrWeights w = TvlqrWeights::reference();
  w.r(0) = 0.0;
  EXPECT_THROW(w.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::core
