#include "wingswarm/core/flight_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "wingswarm/core/integrator.hpp"

namespace wingswarm::core {
namespace {

using testing::edge540;
using testing::random_input;
using testing::random_state;

// Fourth-order central difference of f along coordinate i of z = (x, u).
Eigen::Matrix<double, kNx, kNz> finite_difference_jacobian(const FlightModel& model,
                                                           const StateVector& x,
                                                           const InputVector& u) {
  Eigen::Matrix<double, kNx, kNz> j;
  for (int i = 0; i < kNz; ++i) {
    auto eval = [&](double step) {
      StateVector xs = x;
      InputVector us = u;
      if (i < kNx) xs(i) += step; else us(i - kNx) += step;
      return model.f(xs, us);
    };
    const double h = 1e-4;
    j.col(i) = (8.0 * (eval(h) - eval(-h)) - (eval(2 * h) - eval(-2 * h))) / (12.0 * h);
  }
  return j;
}

TEST(FlightModel, JacobianMatchesCentralFiniteDifferencesAt200RandomStates) {
  const FlightModel model(edge540());
  std::mt19937_64 rng(20261212);
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    StateVector xdot;
    StateMatrix a;
    InputMatrix b;
    model.linearize(x, u, &xdot, &a, &b);
    ASSERT_LT((xdot - model.f(x, u)).norm(), 1e-12 * (1.0 + xdot.norm()));
    Eigen::Matrix<double, kNx, kNz> ad;
    ad << a, b;
    const Eigen::Matrix<double, kNx, kNz> fd = finite_difference_jacobian(model, x, u);
    for (int r = 0; r < kNx; ++r) {
      for (int c = 0; c < kNz; ++c) {
        const double err = std::abs(ad(r, c) - fd(r, c)) / std::max(1.0, std::abs(fd(r, c)));
        worst = std::max(worst, err);
        ASSERT_LT(err, 1e-6) << "trial " << trial << " d xdot[" << r << "] / d z[" << c
                             << "]: AD " << ad(r, c) << " FD " << fd(r, c);
      }
    }
  }
  std::printf("worst relative Jacobian error over 200 states: %.3g\n", worst);
}

TEST(FlightModel, BlockwiseJacobianEqualsWholeModelForwardAD) {
  // The assembled block derivatives must equal 20-direction AD through the whole template.
  const FlightModel model(edge540());
  std::mt19937_64 rng(7);
  using D = Dual<double, kNz>;
  for (int trial = 0; trial < 50; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    D xd[kNz], ud[kNu], out[kNx];
    for (int i = 0; i < kNx; ++i) xd[i] = D::variable(x(i), i);
    for (int i = 0; i < kNu; ++i) ud[i] = D::variable(u(i), kNx + i);
    model.dynamics(xd, ud, out);
    StateVector xdot;
    StateMatrix a;
    InputMatrix b;
    model.linearize(x, u, &xdot, &a, &b);
    for (int r = 0; r < kNx; ++r) {
      EXPECT_NEAR(out[r].v, xdot(r), 1e-12 * (1.0 + std::abs(xdot(r))));
      for (int c = 0; c < kNz; ++c) {
        const double blockwise = c < kNx ? a(r, c) : b(r, c - kNx);
        EXPECT_NEAR(out[r].d[c], blockwise, 1e-10 * (1.0 + std::abs(blockwise)));
      }
    }
  }
}

TEST(FlightModel, WeightedHessianMatchesFiniteDifferencesOfTheJacobian) {
  const FlightModel model(edge540());
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> uw(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    StateVector w;
    for (int i = 0; i < kNx; ++i) w(i) = uw(rng);
    Eigen::Matrix<double, kNz, kNz> h;
    model.weighted_hessian(x, u, w, &h);
    ASSERT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + h.norm()));
    // Column i of the Hessian is d/dz_i of the gradient J^T w (4th-order central differences).
    auto gradient = [&](const StateVector& xs, const InputVector& us) {
      StateVector xdot;
      StateMatrix a;
      InputMatrix b;
      model.linearize(xs, us, &xdot, &a, &b);
      Eigen::Matrix<double, kNz, 1> g;
      g << a.transpose() * w, b.transpose() * w;
      return g;
    };
    for (int i = 0; i < kNz; ++i) {
      auto at = [&](double step) {
        StateVector xs = x;
        InputVector us = u;
        if (i < kNx) xs(i) += step; else us(i - kNx) += step;
        return gradient(xs, us);
      };
      const double e = 1e-4;
      const Eigen::Matrix<double, kNz, 1> fd =
          (8.0 * (at(e) - at(-e)) - (at(2 * e) - at(-2 * e))) / (12.0 * e);
      for (int r = 0; r < kNz; ++r) {
        ASSERT_NEAR(h(r, i), fd(r), 1e-6 * std::max(1.0, std::abs(fd(r))))
            << "trial " << trial << " H(" << r << "," << i << ")";
      }
    }
  }
}

TEST(FlightModel, WeightedHessianEqualsNestedForwardADThroughTheWholeModel) {
  // The closed-form second derivatives (plates, backwash, rigid body) must equal 20 x 20
  // nested forward AD through the whole template, to rounding.
  const FlightModel model(edge540());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uw(-1.0, 1.0);
  using D1 = Dual<double, kNz>;
  using D2 = Dual<D1, kNz>;
  auto var = [](double value, int i) {
    D2 r(D1::variable(value, i), {});
    for (int k = 0; k < kNz; ++k) r.d[k] = D1(0.0);
    r.d[i] = D1(1.0);
    return r;
  };
  for (int trial = 0; trial < 30; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    StateVector w;
    for (int i = 0; i < kNx; ++i) w(i) = uw(rng);
    std::vector<D2> xd(kNx), ud(kNu), out(kNx);
    for (int i = 0; i < kNx; ++i) xd[i] = var(x(i), i);
    for (int i = 0; i < kNu; ++i) ud[i] = var(u(i), kNx + i);
    model.dynamics(xd.data(), ud.data(), out.data());
    Eigen::Matrix<double, kNz, kNz> h;
    model.weighted_hessian(x, u, w, &h);
    for (int r = 0; r < kNz; ++r) {
      for (int c = 0; c < kNz; ++c) {
        double ad = 0.0;
        for (int i = 0; i < kNx; ++i) ad += w(i) * out[i].d[r].d[c];
        ASSERT_NEAR(h(r, c), ad, 1e-10 * (1.0 + std::abs(ad)))
            << "trial " << trial << " H(" << r << "," << c << ")";
      }
    }
  }
}

AircraftParameters vacuum() {
  AircraftParameters p = edge540();
  p.air_density = 0.0;
  return p;
}

TEST(FlightModel, WithoutAirAFreeFallFollowsTheExactParabola) {
  const FlightModel model(vacuum());
  StateVector x = StateVector::Zero();
  x.segment<3>(ix::kPx) << 1.0, -2.0, 30.0;
  x.segment<3>(ix::kRoll) << 0.3, -0.4, 1.1;
  x.segment<3>(ix::kVx) << 4.0, 1.0, -0.5;  // body frame
  const Eigen::Vector3d p0 = x.segment<3>(ix::kPx);
  const Eigen::Vector3d v0_W = rotation_matrix(x.segment<3>(ix::kRoll)) * x.segment<3>(ix::kVx);
  const InputVector u = InputVector::Zero();
  const double g = model.parameters().gravity;
  for (double t = 0.0; t < 2.0 - 1e-9; t += 0.5) {
    x = rk4_integrate(model, x, u, 0.5, 0.01);
    const double tt = t + 0.5;
    const Eigen::Vector3d expected = p0 + v0_W * tt - 0.5 * g * tt * tt * Eigen::Vector3d::UnitZ();
    EXPECT_LT((x.segment<3>(ix::kPx) - expected).norm(), 1e-9) << "at t = " << tt;
  }
  // Attitude does not change without torque or rotation.
  EXPECT_NEAR(x(ix::kRoll), 0.3, 1e-12);
  EXPECT_NEAR(x(ix::kYaw), 1.1, 1e-12);
}

TEST(FlightModel, WithoutAirTorqueFreeTumblingConservesEnergyAndAngularMomentum) {
  const FlightModel model(vacuum());
  const Eigen::Matrix3d j = model.parameters().inertia;
  StateVector x = StateVector::Zero();
  x.segment<3>(ix::kWx) << 6.0, 0.4, -0.5;  // near the stable minor axis: no gimbal lock
  const InputVector u = InputVector::Zero();
  auto energy = [&](const StateVector& s) {
    const Eigen::Vector3d w = s.segment<3>(ix::kWx);
    return 0.5 * w.dot(j * w);
  };
  auto momentum_W = [&](const StateVector& s) {
    return Eigen::Vector3d(rotation_matrix(s.segment<3>(ix::kRoll)) * j * s.segment<3>(ix::kWx));
  };
  const double e0 = energy(x);
  const Eigen::Vector3d h0 = momentum_W(x);
  for (int i = 0; i < 50; ++i) {
    x = rk4_integrate(model, x, u, 0.1, 1e-3);
    ASSERT_LT(std::abs(x(ix::kPitch)), 1.2) << "test premise: stay away from gimbal lock";
    EXPECT_NEAR(energy(x), e0, 1e-9 * e0);
    EXPECT_LT((momentum_W(x) - h0).norm(), 1e-8 * h0.norm());
  }
  // It did tumble: the body rates changed direction in B.
  EXPECT_GT(std::abs(x(ix::kWy) - 0.4) + std::abs(x(ix::kWz) + 0.5), 0.05);
}

TEST(FlightModel, EverySurfaceForceOpposesItsNormalVelocityThroughTheAir) {
  const FlightModel model(edge540());
  std::mt19937_64 rng(11);
  const AircraftParameters& p = model.parameters();
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    const auto forces = model.surface_forces(x, u);
    ASSERT_EQ(forces.size(), p.surfaces.size());
    for (std::size_t i = 0; i < forces.size(); ++i) {
      const SurfaceForce& sf = forces[i];
      // Along the plate normal only.
      EXPECT_LT((sf.force_B - sf.normal_force * sf.normal_B).norm(), 1e-12);
      // Opposes the normal velocity: f_n * v_n <= 0, and has the flat-plate magnitude.
      EXPECT_LE(sf.normal_force * sf.v_S.z(), 0.0) << p.surfaces[i].name;
      const double expected = p.air_density * p.surfaces[i].effective_area() * std::abs(sf.v_S.z()) *
                              std::sqrt(sf.v_S.squaredNorm() + 1e-6);
      EXPECT_NEAR(std::abs(sf.normal_force), expected, 1e-12 + 1e-9 * expected);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 200 * static_cast<int>(p.surfaces.size()));
}

TEST(FlightModel, ALevelPlateSinkingThroughStillAirGetsAnUpwardForce) {
  const FlightModel model(edge540());
  StateVector x = StateVector::Zero();
  x(ix::kVz) = -2.0;  // sinking, level, no forward speed, no thrust
  Eigen::Vector3d force, moment;
  model.wrench(x, InputVector::Zero(), &force, &moment);
  EXPECT_GT(force.z(), 0.0);
  EXPECT_NEAR(force.y(), 0.0, 1e-12);
}

StateVector mirror_state(const StateVector& x) {
  StateVector m = x;
  for (int i : {ix::kPy, ix::kRoll, ix::kYaw, ix::kAileron, ix::kRudder, ix::kVy, ix::kWx, ix::kWz}) {
    m(i) = -x(i);
  }
  return m;
}
InputVector mirror_input(const InputVector& u) {
  InputVector m = u;
  m(iu::kAileronRate) = -u(iu::kAileronRate);
  m(iu::kRudderRate) = -u(iu::kRudderRate);
  return m;
}

TEST(FlightModel, MirroredStateAndControlsGiveMirroredForcesAndMoments) {
  const FlightModel model(edge540());
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 200; ++trial) {
    const StateVector x = random_state(rng);
    const InputVector u = random_input(rng);
    Eigen::Vector3d f, m, fm, mm;
    model.wrench(x, u, &f, &m);
    model.wrench(mirror_state(x), mirror_input(u), &fm, &mm);
    const double scale = 1e-12 * (1.0 + f.norm() + m.norm());
    EXPECT_NEAR(fm.x(), f.x(), scale);
    EXPECT_NEAR(fm.y(), -f.y(), scale);
    EXPECT_NEAR(fm.z(), f.z(), scale);
    EXPECT_NEAR(mm.x(), -m.x(), scale);
    EXPECT_NEAR(mm.y(), m.y(), scale);
    EXPECT_NEAR(mm.z(), -m.z(), scale);
    // And the whole state derivative mirrors.
    const StateVector d = model.f(x, u), dm = model.f(mirror_state(x), mirror_input(u));
    EXPECT_LT((dm - mirror_state(d)).norm(), 1e-10 * (1.0 + d.norm()));
  }
}

TEST(FlightModel, BackwashIsZeroWithoutThrustAndGrowsWithIt) {
  const FlightModel model(edge540());
  const Vec3<double> v(4.0, 0.0, -1.0), w(0.0, 0.0, 0.0);
  EXPECT_LT(model.backwash_speed(v, w, 0.0), 1e-3);
  const double static_thrust = model.backwash_speed(Vec3<double>(0, 0, 0), w, 1.0);
  // Actuator disk at rest: v = sqrt(2 T / (rho S)).
  const AircraftParameters& p = model.parameters();
  EXPECT_NEAR(static_thrust, std::sqrt(2.0 / (p.air_density * p.prop_disk_area)), 1e-3);
  EXPECT_GT(model.backwash_speed(v, w, 1.5), model.backwash_speed(v, w, 0.5));
}

}  // namespace
}  // namespace wingswarm::core
