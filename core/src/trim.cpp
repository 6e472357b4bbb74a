#include "wingswarm/core/trim.hpp"

#include <Eigen/Dense>

#include <array>
#include <cmath>

namespace wingswarm::core {

namespace {

constexpr int kMaxIterations = 100;
constexpr double kTolerance = 1e-10;

// Damped (Levenberg-Marquardt) Newton on residual(q) = 0, with derivatives by forward AD.
template <int N, class Residual>
bool solve(Eigen::Matrix<double, N, 1>* q, Residual residual, int* iterations, double* norm) {
  using D = Dual<double, N>;
  double lambda = 1e-6;
  auto evaluate = [&](const Eigen::Matrix<double, N, 1>& qv, Eigen::Matrix<double, N, 1>* r,
                      Eigen::Matrix<double, N, N>* j) {
    std::array<D, N> qd;
    for (int i = 0; i < N; ++i) qd[i] = D::variable(qv(i), i);
    const std::array<D, N> rd = residual(qd);
    for (int i = 0; i < N; ++i) {
      (*r)(i) = rd[i].v;
      for (int k = 0; k < N; ++k) (*j)(i, k) = rd[i].d[k];
    }
  };
  Eigen::Matrix<double, N, 1> r;
  Eigen::Matrix<double, N, N> j;
  evaluate(*q, &r, &j);
  for (*iterations = 0; *iterations < kMaxIterations; ++*iterations) {
    *norm = r.cwiseAbs().maxCoeff();
    if (!std::isfinite(*norm)) return false;
    if (*norm < kTolerance) return true;
    const Eigen::Matrix<double, N, N> jtj = j.transpose() * j;
    const Eigen::Matrix<double, N, 1> g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      const Eigen::Matrix<double, N, N> h =
          jtj + lambda * Eigen::Matrix<double, N, N>(jtj.diagonal().asDiagonal()) +
          1e-12 * Eigen::Matrix<double, N, N>::Identity();
      Eigen::Matrix<double, N, 1> step = -h.ldlt().solve(g);
      // Keep angles sensible: at most 0.2 rad (or 0.2 N) per step.
      const double big = step.cwiseAbs().maxCoeff();
      if (big > 0.2) step *= 0.2 / big;
      const Eigen::Matrix<double, N, 1> trial = *q + step;
      Eigen::Matrix<double, N, 1> rt;
      Eigen::Matrix<double, N, N> jt;
      evaluate(trial, &rt, &jt);
      if (rt.allFinite() && rt.squaredNorm() < r.squaredNorm()) {
        *q = trial;
        r = rt;
        j = jt;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  *norm = r.cwiseAbs().maxCoeff();
  return *norm < 1e-8;
}

template <class D>
void set_vec(D* x, int first, const Vec3<D>& v) {
  x[first] = v.x;
  x[first + 1] = v.y;
  x[first + 2] = v.z;
}

void finish(const FlightModel& model, TrimResult* result) {
  const AircraftParameters& p = model.parameters();
  result->u(iu::kThrottle) = -p.thrust_a * result->x(ix::kThrust) / p.thrust_b;
  const Eigen::Vector3d v_W =
      rotation_matrix(result->x.segment<3>(ix::kRoll)) * result->x.segment<3>(ix::kVx);
  result->flight_path_angle = std::atan2(v_W.z(), v_W.head<2>().norm());
  const auto forces = model.surface_forces(result->x, result->u);
  for (std::size_t i = 0; i < p.surfaces.size(); ++i) {
    if (p.surfaces[i].name == "wing_right") result->wing_angle_of_attack = forces[i].angle_of_attack;
  }
  if (!result->converged && result->message.empty()) result->message = "Newton did not converge";
}

}  // namespace

bool TrimResult::feasible(const AircraftParameters& p) const {
  const double throttle = u(iu::kThrottle);
  return converged && throttle > 0.0 && throttle < 1.0 &&
         x.segment<3>(ix::kAileron).cwiseAbs().maxCoeff() < p.deflection_limit;
}

TrimResult trim_level_flight(const FlightModel& model, double airspeed) {
  TrimResult result;
  if (!(airspeed > 0.0)) {
    result.message = "airspeed must be positive";
    return result;
  }
  using D = Dual<double, 3>;
  auto residual = [&](const std::array<D, 3>& q) {
    D x[kNx], u[kNu], xd[kNx];
    for (auto& v : x) v = D(0.0);
    for (auto& v : u) v = D(0.0);
    x[ix::kPitch] = q[0];
    x[ix::kElevator] = q[1];
    x[ix::kThrust] = q[2];
    u[iu::kThrottle] = -model.parameters().thrust_a / model.parameters().thrust_b * q[2];
    set_vec(x, ix::kVx, Vec3<D>(airspeed * cos(q[0]), D(0.0), airspeed * sin(q[0])));
    model.dynamics(x, u, xd);
    return std::array<D, 3>{xd[ix::kVx], xd[ix::kVz], xd[ix::kWy]};
  };
  Eigen::Vector3d q(-0.2, 0.0, 0.3);
  result.converged = solve<3>(&q, residual, &result.iterations, &result.residual);
  result.x(ix::kPitch) = q(0);
  result.x(ix::kElevator) = q(1);
  result.x(ix::kThrust) = q(2);
  result.x(ix::kVx) = airspeed * std::cos(q(0));
  result.x(ix::kVz) = airspeed * std::sin(q(0));
  finish(model, &result);
  return result;
}

TrimResult trim_glide(const FlightModel& model, double airspeed) {
  TrimResult result;
  if (!(airspeed > 0.0)) {
    result.message = "airspeed must be positive";
    return result;
  }
  using D = Dual<double, 3>;
  // q = (pitch, elevator, flight-path angle); thrust and throttle zero.
  auto velocity_B = [&](const auto& pitch, const auto& gamma) {
    using S = std::decay_t<decltype(pitch)>;
    const Mat3<S> r = rotation_from_euler(S(0.0), pitch, S(0.0));
    return r.transpose_times(Vec3<S>(airspeed * cos(gamma), S(0.0), airspeed * sin(gamma)));
  };
  auto residual = [&](const std::array<D, 3>& q) {
    D x[kNx], u[kNu], xd[kNx];
    for (auto& v : x) v = D(0.0);
    for (auto& v : u) v = D(0.0);
    x[ix::kPitch] = q[0];
    x[ix::kElevator] = q[1];
    set_vec(x, ix::kVx, velocity_B(q[0], q[2]));
    model.dynamics(x, u, xd);
    return std::array<D, 3>{xd[ix::kVx], xd[ix::kVz], xd[ix::kWy]};
  };
  Eigen::Vector3d q(-0.2, 0.0, -0.3);
  result.converged = solve<3>(&q, residual, &result.iterations, &result.residual);
  result.x(ix::kPitch) = q(0);
  result.x(ix::kElevator) = q(1);
  const Vec3<double> v = velocity_B(q(0), q(2));
  result.x.segment<3>(ix::kVx) << v.x, v.y, v.z;
  finish(model, &result);
  return result;
}

TrimResult trim_level_turn(const FlightModel& model, double airspeed, double radius) {
  TrimResult result;
  if (!(airspeed > 0.0) || !(std::abs(radius) > 0.0) || !std::isfinite(radius)) {
    result.message = "airspeed must be positive and the radius finite and non-zero";
    return result;
  }
  const double turn_rate = airspeed / radius;  // about z_W, positive counter-clockwise
  using D = Dual<double, 7>;
  // q = (roll, pitch, track angle, aileron, elevator, rudder, thrust).
  auto kinematics = [&](const auto& roll, const auto& pitch, const auto& track, auto* v_B,
                        auto* w_B) {
    using S = std::decay_t<decltype(roll)>;
    const Mat3<S> r = rotation_from_euler(roll, pitch, S(0.0));
    *v_B = r.transpose_times(Vec3<S>(airspeed * cos(track), airspeed * sin(track), S(0.0)));
    *w_B = r.transpose_times(Vec3<S>(S(0.0), S(0.0), S(turn_rate)));
  };
  auto residual = [&](const std::array<D, 7>& q) {
    D x[kNx], u[kNu], xd[kNx];
    for (auto& v : x) v = D(0.0);
    for (auto& v : u) v = D(0.0);
    x[ix::kRoll] = q[0];
    x[ix::kPitch] = q[1];
    x[ix::kAileron] = q[3];
    x[ix::kElevator] = q[4];
    x[ix::kRudder] = q[5];
    x[ix::kThrust] = q[6];
    u[iu::kThrottle] = -model.parameters().thrust_a / model.parameters().thrust_b * q[6];
    Vec3<D> v_B, w_B;
    kinematics(q[0], q[1], q[2], &v_B, &w_B);
    set_vec(x, ix::kVx, v_B);
    set_vec(x, ix::kWx, w_B);
    model.dynamics(x, u, xd);
    return std::array<D, 7>{xd[ix::kVx], xd[ix::kVy], xd[ix::kVz], xd[ix::kWx],
                            xd[ix::kWy], xd[ix::kWz], v_B.y};
  };
  // Start from level trim, banked into the turn (positive roll lowers the right wing).
  const TrimResult level = trim_level_flight(model, airspeed);
  const double bank = std::atan(airspeed * airspeed / (model.parameters().gravity * std::abs(radius)));
  Eigen::Matrix<double, 7, 1> q;
  q << (radius > 0.0 ? -bank : bank), level.x(ix::kPitch), 0.0, 0.0, level.x(ix::kElevator), 0.0,
      level.x(ix::kThrust);
  result.converged = solve<7>(&q, residual, &result.iterations, &result.residual);
  result.x(ix::kRoll) = q(0);
  result.x(ix::kPitch) = q(1);
  result.x(ix::kAileron) = q(3);
  result.x(ix::kElevator) = q(4);
  result.x(ix::kRudder) = q(5);
  result.x(ix::kThrust) = q(6);
  Vec3<double> v_B, w_B;
  kinematics(q(0), q(1), q(2), &v_B, &w_B);
  result.x.segment<3>(ix::kVx) << v_B.x, v_B.y, v_B.z;
  result.x.segment<3>(ix::kWx) << w_B.x, w_B.y, w_B.z;
  finish(model, &result);
  return result;
}

}  // namespace wingswarm::core
