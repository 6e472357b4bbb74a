// Cost of the flight model and of its Jacobian [A B], three ways: the blockwise forward AD that
// FlightModel::linearize uses, 20-direction forward AD through the whole model (our Dual), and
// Eigen's AutoDiffScalar with a fixed 20-vector of derivatives.

#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include <random>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/flight_model.hpp"

namespace {

using wingswarm::core::FlightModel;
using wingswarm::core::InputMatrix;
using wingswarm::core::InputVector;
using wingswarm::core::kNu;
using wingswarm::core::kNx;
using wingswarm::core::kNz;
using wingswarm::core::StateMatrix;
using wingswarm::core::StateVector;

struct Sample {
  StateVector x;
  InputVector u;
};

const FlightModel& model() {
  static const FlightModel m(wingswarm::core::load_aircraft(wingswarm::core::default_aircraft_file()));
  return m;
}

std::vector<Sample> samples() {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  std::vector<Sample> out(64);
  for (Sample& s : out) {
    s.x = StateVector::Random() * 0.5;
    for (int i = 0; i < kNx; ++i) s.x(i) = 0.5 * d(rng);
    s.x(10) = 4.0 + d(rng);
    s.x(9) = 0.5 + 0.3 * d(rng);
    for (int i = 0; i < kNu; ++i) s.u(i) = d(rng);
    s.u(3) = 0.5;
  }
  return out;
}

void BM_Dynamics(benchmark::State& state) {
  const auto s = samples();
  std::size_t i = 0;
  for (auto _ : state) {
    const Sample& p = s[i++ % s.size()];
    benchmark::DoNotOptimize(model().f(p.x, p.u));
  }
}
BENCHMARK(BM_Dynamics);

void BM_JacobianBlockwiseAD(benchmark::State& state) {
  const auto s = samples();
  std::size_t i = 0;
  StateVector xdot;
  StateMatrix a;
  InputMatrix b;
  for (auto _ : state) {
    const Sample& p = s[i++ % s.size()];
    model().linearize(p.x, p.u, &xdot, &a, &b);
    benchmark::DoNotOptimize(a.data());
    benchmark::DoNotOptimize(b.data());
  }
}
BENCHMARK(BM_JacobianBlockwiseAD);

void BM_WeightedHessianBlockwiseAD(benchmark::State& state) {
  const auto s = samples();
  std::size_t i = 0;
  Eigen::Matrix<double, kNz, kNz> h;
  const StateVector w = StateVector::Constant(0.3);
  for (auto _ : state) {
    const Sample& p = s[i++ % s.size()];
    model().weighted_hessian(p.x, p.u, w, &h);
    benchmark::DoNotOptimize(h.data());
  }
}
BENCHMARK(BM_WeightedHessianBlockwiseAD);

void BM_JacobianWholeModelDual20(benchmark::State& state) {
  const auto s = samples();
  std::size_t i = 0;
  using D = wingswarm::core::Dual<double, kNz>;
  for (auto _ : state) {
    const Sample& p = s[i++ % s.size()];
    D x[kNx], u[kNu], out[kNx];
    for (int k = 0; k < kNx; ++k) x[k] = D::variable(p.x(k), k);
    for (int k = 0; k < kNu; ++k) u[k] = D::variable(p.u(k), kNx + k);
    model().dynamics(x, u, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_JacobianWholeModelDual20);

void BM_JacobianEigenAutoDiff(benchmark::State& state) {
  const auto s = samples();
  std::size_t i = 0;
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, kNz, 1>>;
  for (auto _ : state) {
    const Sample& p = s[i++ % s.size()];
    AD x[kNx], u[kNu], out[kNx];
    for (int k = 0; k < kNx; ++k) x[k] = AD(p.x(k), kNz, k);
    for (int k = 0; k < kNu; ++k) u[k] = AD(p.u(k), kNz, kNx + k);
    model().dynamics(x, u, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_JacobianEigenAutoDiff);

}  // namespace

BENCHMARK_MAIN();
