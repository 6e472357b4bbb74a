#include "wingswarm/core/flight_model.hpp"

#include <stdexcept>

namespace wingswarm::core {

namespace {

Eigen::Matrix3d surface_frame(SurfaceOrientation orientation) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (orientation == SurfaceOrientation::kVertical) {
    // Chord along x_B, span along -z_B, normal along y_B (right-handed: x_S x y_S = z_S).
    r.col(0) = Eigen::Vector3d::UnitX();
    r.col(1) = -Eigen::Vector3d::UnitZ();
    r.col(2) = Eigen::Vector3d::UnitY();
  }
  return r;
}

template <int N>
using D = Dual<double, N>;

template <int N>
Vec3<D<N>> dual_vec(const double* values, int first_direction) {
  return {D<N>::variable(values[0], first_direction), D<N>::variable(values[1], first_direction + 1),
          D<N>::variable(values[2], first_direction + 2)};
}

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

// A fixed plate outside the prop wash, in closed form: its surface-frame velocity is linear in
// (v_B, w_B), v_S = G (v_B, w_B) with G = R_BS0' [I, -[r_h]x], and its normal force is
// f_n = -rho S g(v_S) with g(u) = u_z sqrt(|u|^2 + eps^2).
struct FixedPlateTerms {
  Eigen::Matrix<double, 3, 6> g_matrix;  // G
  Eigen::Vector3d v_S;
  double g = 0.0;                        // g(v_S)
  Eigen::Vector3d dg;                    // dg/du
  Eigen::Matrix3d ddg;                   // d2g/du2
};

FixedPlateTerms fixed_plate_terms(const Eigen::Matrix3d& r_BS0, const Eigen::Vector3d& r_h,
                                  const Eigen::Vector3d& v_B, const Eigen::Vector3d& w_B,
                                  double eps2, bool second_order) {
  FixedPlateTerms t;
  t.g_matrix.leftCols<3>() = r_BS0.transpose();
  t.g_matrix.rightCols<3>() = -r_BS0.transpose() * skew(r_h);
  t.v_S = r_BS0.transpose() * (v_B + w_B.cross(r_h));
  const double n = std::sqrt(t.v_S.squaredNorm() + eps2);
  const double uz = t.v_S.z();
  t.g = uz * n;
  t.dg = (uz / n) * t.v_S;
  t.dg.z() += n;
  if (second_order) {
    t.ddg = (uz / n) * Eigen::Matrix3d::Identity() - (uz / (n * n * n)) * t.v_S * t.v_S.transpose();
    t.ddg.col(2) += t.v_S / n;
    t.ddg.row(2) += t.v_S.transpose() / n;
  }
  return t;
}

}  // namespace

FlightModel::FlightModel(AircraftParameters parameters) : p_(std::move(parameters)) {
  p_.validate(p_.name);
  inertia_inv_ = p_.inertia.inverse();
  eps2_ = p_.airspeed_epsilon * p_.airspeed_epsilon;
  thrust_eps2_ = p_.thrust_epsilon * p_.thrust_epsilon;
  // Without air there is no backwash (and the actuator-disk formula would divide by zero).
  disk_coeff_ = p_.air_density > 0.0 ? 2.0 / (p_.air_density * p_.prop_disk_area) : 0.0;
  for (const Surface& s : p_.surfaces) {
    Plate plate;
    plate.r_BS0 = surface_frame(s.orientation);
    plate.r_h_B = s.r_h_B;
    plate.r_s_S = s.r_s_S;
    plate.rho_s = p_.air_density * s.effective_area();
    plate.gamma = s.backwash;
    switch (s.actuator) {
      case SurfaceActuator::kNone: plate.deflection_index = -1; break;
      case SurfaceActuator::kAileronRight: plate.deflection_index = ix::kAileron; break;
      case SurfaceActuator::kAileronLeft:
        plate.deflection_index = ix::kAileron;
        plate.deflection_sign = -1.0;
        break;
      case SurfaceActuator::kElevator: plate.deflection_index = ix::kElevator; break;
      case SurfaceActuator::kRudder: plate.deflection_index = ix::kRudder; break;
    }
    plates_.push_back(plate);
  }
}

StateVector FlightModel::f(const StateVector& x, const InputVector& u) const {
  StateVector xdot;
  dynamics(x.data(), u.data(), xdot.data());
  return xdot;
}

void FlightModel::linearize(const StateVector& x, const InputVector& u, StateVector* xdot,
                            StateMatrix* a, InputMatrix* b) const {
  // Each block of the model is differentiated over only the inputs it depends on (at most 9),
  // then the blocks are assembled: far cheaper than 20 directions through the whole model.
  a->setZero();
  b->setZero();
  const double* xs = x.data();

  // Position rate: r' = R_WB(roll, pitch, yaw) v_B.
  {
    using D6 = D<6>;
    const Vec3<D6> e = dual_vec<6>(xs + ix::kRoll, 0);
    const Vec3<D6> v = dual_vec<6>(xs + ix::kVx, 3);
    const Vec3<D6> pd = rotation_from_euler(e.x, e.y, e.z) * v;
    const D6* rows[3] = {&pd.x, &pd.y, &pd.z};
    constexpr int cols[6] = {ix::kRoll, ix::kPitch, ix::kYaw, ix::kVx, ix::kVy, ix::kVz};
    for (int r = 0; r < 3; ++r) {
      (*xdot)(ix::kPx + r) = rows[r]->v;
      for (int c = 0; c < 6; ++c) (*a)(ix::kPx + r, cols[c]) = rows[r]->d[c];
    }
  }
  // Euler rates from body rates.
  {
    using D5 = D<5>;
    const D5 roll = D5::variable(xs[ix::kRoll], 0), pitch = D5::variable(xs[ix::kPitch], 1);
    const Vec3<D5> w = dual_vec<5>(xs + ix::kWx, 2);
    const Vec3<D5> ed = euler_rates(roll, pitch, w);
    const D5* rows[3] = {&ed.x, &ed.y, &ed.z};
    constexpr int cols[5] = {ix::kRoll, ix::kPitch, ix::kWx, ix::kWy, ix::kWz};
    for (int r = 0; r < 3; ++r) {
      (*xdot)(ix::kRoll + r) = rows[r]->v;
      for (int c = 0; c < 5; ++c) (*a)(ix::kRoll + r, cols[c]) = rows[r]->d[c];
    }
  }
  // Actuators.
  for (int i = 0; i < 3; ++i) {
    (*xdot)(ix::kAileron + i) = u(iu::kAileronRate + i);
    (*b)(ix::kAileron + i, iu::kAileronRate + i) = 1.0;
  }
  (*xdot)(ix::kThrust) = p_.thrust_a * xs[ix::kThrust] + p_.thrust_b * u(iu::kThrottle);
  (*a)(ix::kThrust, ix::kThrust) = p_.thrust_a;
  (*b)(ix::kThrust, iu::kThrottle) = p_.thrust_b;

  // Forces and moments, with their derivatives over z = (x, u).
  Eigen::Vector3d force(xs[ix::kThrust], 0.0, 0.0), moment = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, kNz> d_force = Eigen::Matrix<double, 3, kNz>::Zero();
  Eigen::Matrix<double, 3, kNz> d_moment = Eigen::Matrix<double, 3, kNz>::Zero();
  d_force(0, ix::kThrust) = 1.0;
  for (const Plate& plate : plates_) {
    if (!plate.needs_thrust_input()) {
      const FixedPlateTerms t = fixed_plate_terms(plate.r_BS0, plate.r_h_B, x.segment<3>(ix::kVx),
                                                  x.segment<3>(ix::kWx), eps2_, false);
      const Eigen::Vector3d n_B = plate.r_BS0.col(2);
      const Eigen::Vector3d lever_n = plate.r_h_B.cross(n_B);
      const double f_n = -plate.rho_s * t.g;
      const Eigen::Matrix<double, 1, 6> df_n = -plate.rho_s * t.dg.transpose() * t.g_matrix;
      force += f_n * n_B;
      moment += f_n * lever_n;
      d_force.block<3, 6>(0, ix::kVx) += n_B * df_n;
      d_moment.block<3, 6>(0, ix::kVx) += lever_n * df_n;
      continue;
    }
    // Inputs: v_B (3), w_B (3), thrust, signed deflection, signed deflection rate.
    using D9 = D<9>;
    const Vec3<D9> v = dual_vec<9>(xs + ix::kVx, 0), w = dual_vec<9>(xs + ix::kWx, 3);
    const D9 thrust = D9::variable(xs[ix::kThrust], 6);
    D9 delta(0.0), delta_rate(0.0);
    if (plate.deflection_index >= 0) {
      delta = D9::variable(plate.deflection_sign * xs[plate.deflection_index], 7);
      delta_rate =
          D9::variable(plate.deflection_sign * u(plate.deflection_index - ix::kAileron), 8);
    }
    const D9 bw = backwash_speed(v, w, thrust);
    Vec3<D9> f, m;
    plate_wrench(plate, v, w, delta, delta_rate, bw, &f, &m);
    const D9* fr[3] = {&f.x, &f.y, &f.z};
    const D9* mr[3] = {&m.x, &m.y, &m.z};
    for (int r = 0; r < 3; ++r) {
      force(r) += fr[r]->v;
      moment(r) += mr[r]->v;
      for (int c = 0; c < 6; ++c) {
        d_force(r, ix::kVx + c) += fr[r]->d[c];
        d_moment(r, ix::kVx + c) += mr[r]->d[c];
      }
      d_force(r, ix::kThrust) += fr[r]->d[6];
      d_moment(r, ix::kThrust) += mr[r]->d[6];
      if (plate.deflection_index >= 0) {
        const int xi = plate.deflection_index;
        const int ui = kNx + plate.deflection_index - ix::kAileron;
        d_force(r, xi) += plate.deflection_sign * fr[r]->d[7];
        d_moment(r, xi) += plate.deflection_sign * mr[r]->d[7];
        d_force(r, ui) += plate.deflection_sign * fr[r]->d[8];
        d_moment(r, ui) += plate.deflection_sign * mr[r]->d[8];
      }
    }
  }

  // Gravity in B and its derivative over roll and pitch.
  const double g = p_.gravity;
  const double cr = std::cos(xs[ix::kRoll]), sr = std::sin(xs[ix::kRoll]);
  const double cp = std::cos(xs[ix::kPitch]), sp = std::sin(xs[ix::kPitch]);
  const Eigen::Vector3d g_B(g * sp, -g * cp * sr, -g * cp * cr);
  Eigen::Matrix<double, 3, 2> d_g;
  d_g << 0.0, g * cp, -g * cp * cr, g * sp * sr, g * cp * sr, g * sp * cr;

  const Eigen::Vector3d v_B = x.segment<3>(ix::kVx), w_B = x.segment<3>(ix::kWx);
  const double inv_m = 1.0 / p_.mass;
  xdot->segment<3>(ix::kVx) = inv_m * force + g_B - w_B.cross(v_B);
  const Eigen::Vector3d jw = p_.inertia * w_B;
  xdot->segment<3>(ix::kWx) = inertia_inv_ * (moment - w_B.cross(jw));

  const Eigen::Matrix<double, 3, kNz> dv = inv_m * d_force;
  const Eigen::Matrix<double, 3, kNz> dw = inertia_inv_ * d_moment;
  a->block<3, kNx>(ix::kVx, 0) = dv.leftCols<kNx>();
  b->block<3, kNu>(ix::kVx, 0) = dv.rightCols<kNu>();
  a->block<3, kNx>(ix::kWx, 0) = dw.leftCols<kNx>();
  b->block<3, kNu>(ix::kWx, 0) = dw.rightCols<kNu>();
  a->block<3, 2>(ix::kVx, ix::kRoll) += d_g;
  // d(-w x v)/dv = -[w]x, d(-w x v)/dw = [v]x.
  a->block<3, 3>(ix::kVx, ix::kVx) -= skew(w_B);
  a->block<3, 3>(ix::kVx, ix::kWx) += skew(v_B);
  // d(-J^-1 (w x J w))/dw = -J^-1 ([w]x J - [J w]x).
  a->block<3, 3>(ix::kWx, ix::kWx) -= inertia_inv_ * (skew(w_B) * p_.inertia - skew(jw));
}

namespace {

template <int N>
using D2 = Dual<Dual<double, N>, N>;

// A second-order variable: value x, first derivative 1 along i at both levels.
template <int N>
D2<N> var2(double x, int i) {
  D2<N> r;
  r.v = Dual<double, N>::variable(x, i);
  for (int k = 0; k < N; ++k) r.d[k] = Dual<double, N>(0.0);
  r.d[i] = Dual<double, N>(1.0);
  return r;
}

template <int N>
Vec3<D2<N>> var2_vec(const double* values, int first) {
  return {var2<N>(values[0], first), var2<N>(values[1], first + 1),
          var2<N>(values[2], first + 2)};
}

// Adds the N x N Hessian of s, scaled by signs, at z indices idx.
template <int N>
void scatter(const D2<N>& s, const int (&idx)[N], const double (&sign)[N],
             Eigen::Matrix<double, kNz, kNz>* h) {
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) (*h)(idx[i], idx[j]) += sign[i] * sign[j] * s.d[i].d[j];
  }
}

template <class S>
S weighted(const Eigen::Vector3d& w, const Vec3<S>& v) {
  return w.x() * v.x + w.y() * v.y + w.z() * v.z;
}

}  // namespace

void FlightModel::weighted_hessian(const StateVector& x, const InputVector& u,
                                   const StateVector& w,
                                   Eigen::Matrix<double, kNz, kNz>* hessian) const {
  hessian->setZero();
  const double* xs = x.data();
  const Eigen::Vector3d w_p = w.segment<3>(ix::kPx), w_e = w.segment<3>(ix::kRoll);
  const Eigen::Vector3d w_v = w.segment<3>(ix::kVx), w_w = w.segment<3>(ix::kWx);
  // Weights of the force and moment sums: w_v . F/m + w_w . J^-1 M = a . F + b . M.
  const Eigen::Vector3d a = w_v / p_.mass;
  const Eigen::Vector3d b = inertia_inv_.transpose() * w_w;

  // Position rate.
  if (w_p.squaredNorm() > 0.0) {
    const Vec3<D2<6>> e = var2_vec<6>(xs + ix::kRoll, 0), v = var2_vec<6>(xs + ix::kVx, 3);
    const D2<6> s = weighted(w_p, rotation_from_euler(e.x, e.y, e.z) * v);
    constexpr int idx[6] = {ix::kRoll, ix::kPitch, ix::kYaw, ix::kVx, ix::kVy, ix::kVz};
    constexpr double sign[6] = {1, 1, 1, 1, 1, 1};
    scatter<6>(s, idx, sign, hessian);
  }
  // Euler rates.
  if (w_e.squaredNorm() > 0.0) {
    const D2<5> roll = var2<5>(xs[ix::kRoll], 0), pitch = var2<5>(xs[ix::kPitch], 1);
    const Vec3<D2<5>> om = var2_vec<5>(xs + ix::kWx, 2);
    const D2<5> s = weighted(w_e, euler_rates(roll, pitch, om));
    constexpr int idx[5] = {ix::kRoll, ix::kPitch, ix::kWx, ix::kWy, ix::kWz};
    constexpr double sign[5] = {1, 1, 1, 1, 1};
    scatter<5>(s, idx, sign, hessian);
  }
  if (a.squaredNorm() == 0.0 && b.squaredNorm() == 0.0) return;

  // Rigid-body terms: w_v . (g_B - w x v) - b . (w x J w) over roll, pitch, v, w.
  {
    const D2<8> roll = var2<8>(xs[ix::kRoll], 0), pitch = var2<8>(xs[ix::kPitch], 1);
    const Vec3<D2<8>> v = var2_vec<8>(xs + ix::kVx, 2), om = var2_vec<8>(xs + ix::kWx, 5);
    const double g = p_.gravity;
    const D2<8> cp = cos(pitch);
    const Vec3<D2<8>> g_B(g * sin(pitch), -g * cp * sin(roll), -g * cp * cos(roll));
    const D2<8> s = weighted(w_v, g_B - cross(om, v)) - weighted(b, cross(om, mul(p_.inertia, om)));
    constexpr int idx[8] = {ix::kRoll, ix::kPitch, ix::kVx, ix::kVy, ix::kVz,
                            ix::kWx,   ix::kWy,    ix::kWz};
    constexpr double sign[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    scatter<8>(s, idx, sign, hessian);
  }

  for (const Plate& plate : plates_) {
    if (!plate.needs_thrust_input()) {
      // s = a . F + b . M = c f_n with c = a . n + b . (r_h x n) constant: closed form.
      const FixedPlateTerms t = fixed_plate_terms(plate.r_BS0, plate.r_h_B, x.segment<3>(ix::kVx),
                                                  x.segment<3>(ix::kWx), eps2_, true);
      const Eigen::Vector3d n_B = plate.r_BS0.col(2);
      const double c = a.dot(n_B) + b.dot(plate.r_h_B.cross(n_B));
      hessian->block<6, 6>(ix::kVx, ix::kVx) +=
          (-plate.rho_s * c) * (t.g_matrix.transpose() * t.ddg * t.g_matrix);
      continue;
    }
    const Vec3<D2<9>> v = var2_vec<9>(xs + ix::kVx, 0), om = var2_vec<9>(xs + ix::kWx, 3);
    const D2<9> thrust = var2<9>(xs[ix::kThrust], 6);
    const bool actuated = plate.deflection_index >= 0;
    const double sg = plate.deflection_sign;
    D2<9> delta(0.0), delta_rate(0.0);
    if (actuated) {
      delta = var2<9>(sg * xs[plate.deflection_index], 7);
      delta_rate = var2<9>(sg * u(plate.deflection_index - ix::kAileron), 8);
    }
    const D2<9> bw = backwash_speed(v, om, thrust);
    Vec3<D2<9>> f, m;
    plate_wrench(plate, v, om, delta, delta_rate, bw, &f, &m);
    const D2<9> s = weighted(a, f) + weighted(b, m);
    if (actuated) {
      const int idx[9] = {ix::kVx, ix::kVy, ix::kVz, ix::kWx, ix::kWy, ix::kWz, ix::kThrust,
                          plate.deflection_index, kNx + plate.deflection_index - ix::kAileron};
      const double sign[9] = {1, 1, 1, 1, 1, 1, 1, sg, sg};
      scatter<9>(s, idx, sign, hessian);
    } else {
      // Backwash-fed fixed plate: the deflection directions are zero; only the first 7 matter.
      for (int i = 0; i < 7; ++i) {
        const int zi = i < 6 ? ix::kVx + i : ix::kThrust;
        for (int j = 0; j < 7; ++j) {
          const int zj = j < 6 ? ix::kVx + j : ix::kThrust;
          (*hessian)(zi, zj) += s.d[i].d[j];
        }
      }
    }
  }
}

std::vector<SurfaceForce> FlightModel::surface_forces(const StateVector& x,
                                                      const InputVector& u) const {
  const Vec3<double> v_B(x.segment<3>(ix::kVx)), w_B(x.segment<3>(ix::kWx));
  const double bw = backwash_speed(v_B, w_B, x(ix::kThrust));
  std::vector<SurfaceForce> out;
  out.reserve(plates_.size());
  for (const Plate& plate : plates_) {
    double delta = 0.0, delta_rate = 0.0;
    if (plate.deflection_index >= 0) {
      delta = plate.deflection_sign * x(plate.deflection_index);
      delta_rate = plate.deflection_sign * u(plate.deflection_index - ix::kAileron);
    }
    Vec3<double> f, m;
    plate_wrench(plate, v_B, w_B, delta, delta_rate, bw, &f, &m);
    // Recompute the surface-frame velocity for the diagnostics.
    const Eigen::Matrix3d r_BS =
        plate.r_BS0 * Eigen::AngleAxisd(delta, Eigen::Vector3d::UnitY()).toRotationMatrix();
    Eigen::Vector3d v_h = Eigen::Vector3d(v_B.x, v_B.y, v_B.z) +
                          Eigen::Vector3d(w_B.x, w_B.y, w_B.z).cross(plate.r_h_B);
    v_h.x() += plate.gamma * bw;
    const Eigen::Vector3d w_S =
        r_BS.transpose() * Eigen::Vector3d(w_B.x, w_B.y, w_B.z) + Eigen::Vector3d(0, delta_rate, 0);
    SurfaceForce sf;
    sf.v_S = r_BS.transpose() * v_h + w_S.cross(plate.r_s_S);
    sf.normal_B = r_BS.col(2);
    sf.force_B = Eigen::Vector3d(f.x, f.y, f.z);
    sf.moment_B = Eigen::Vector3d(m.x, m.y, m.z);
    sf.normal_force = sf.force_B.dot(sf.normal_B);
    sf.angle_of_attack = std::atan2(sf.v_S.z(), sf.v_S.x());
    out.push_back(sf);
  }
  return out;
}

void FlightModel::wrench(const StateVector& x, const InputVector& u, Eigen::Vector3d* force_B,
                         Eigen::Vector3d* moment_B) const {
  *force_B = Eigen::Vector3d(x(ix::kThrust), 0.0, 0.0);
  *moment_B = Eigen::Vector3d::Zero();
  for (const SurfaceForce& sf : surface_forces(x, u)) {
    *force_B += sf.force_B;
    *moment_B += sf.moment_B;
  }
}

}  // namespace wingswarm::core
