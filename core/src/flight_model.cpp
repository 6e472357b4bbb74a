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

// The backwash speed bw(v_B, w_B, thrust) = sqrt(s + D t) - sqrt(s), s = |v_B + w_B x r_p|^2 +
// eps^2, t = (thrust + sqrt(thrust^2 + eps_t^2))/2, with its gradient and Hessian over
// p = (v_B, w_B, thrust), in closed form (shared by every plate in the prop wash).
struct BackwashTerms {
  double value = 0.0;
  Eigen::Matrix<double, 7, 1> grad;
  Eigen::Matrix<double, 7, 7> hess;
};

BackwashTerms backwash_terms(const Eigen::Vector3d& r_p, double eps2, double thrust_eps2,
                             double disk, const Eigen::Vector3d& v_B, const Eigen::Vector3d& w_B,
                             double thrust, bool second_order) {
  BackwashTerms b;
  Eigen::Matrix<double, 3, 6> dvp;  // d(v_B + w_B x r_p)/d(v_B, w_B)
  dvp.leftCols<3>().setIdentity();
  dvp.rightCols<3>() = -skew(r_p);
  const Eigen::Vector3d vp = v_B + w_B.cross(r_p);
  const double s = vp.squaredNorm() + eps2;
  const double root = std::sqrt(thrust * thrust + thrust_eps2);
  const double t = 0.5 * (thrust + root);
  const double dt = 0.5 * (1.0 + thrust / root);
  const double a1 = std::sqrt(s + disk * t), a0 = std::sqrt(s);
  b.value = a1 - a0;
  const double bs = 0.5 / a1 - 0.5 / a0, bt = 0.5 * disk / a1;
  const Eigen::Matrix<double, 6, 1> ds = 2.0 * dvp.transpose() * vp;
  b.grad.head<6>() = bs * ds;
  b.grad(6) = bt * dt;
  if (second_order) {
    const double ddt = 0.5 * thrust_eps2 / (root * root * root);
    const double a13 = a1 * a1 * a1, a03 = a0 * a0 * a0;
    const double bss = -0.25 / a13 + 0.25 / a03, bst = -0.25 * disk / a13;
    const double btt = -0.25 * disk * disk / a13;
    b.hess.topLeftCorner<6, 6>() = bss * ds * ds.transpose() + (2.0 * bs) * dvp.transpose() * dvp;
    b.hess.block<6, 1>(0, 6) = (bst * dt) * ds;
    b.hess.block<1, 6>(6, 0) = (bst * dt) * ds.transpose();
    b.hess(6, 6) = btt * dt * dt + bt * ddt;
  }
  return b;
}

// A plate that moves or sits in the prop wash, in closed form. Inputs y = (v_B, w_B, thrust,
// delta, delta_rate), delta and its rate signed as the plate sees them. The surface frame R_BS =
// R_BS0 Ry(delta) has axes x_S = c e0 - s e2, y_S = e1, z_S = s e0 + c e2 (so x_S' = -z_S,
// z_S' = x_S); its velocity through the air is
//   v_S = R' v_h + (R' w_B) x r_s + delta_rate (e_y x r_s),  v_h = v_B + w_B x r_h + gamma bw e_x,
// linear in q = (v_B, w_B, bw) at fixed delta. The normal force is f_n = -rho S g(v_S), the force
// f_n z_S and the moment f_n (l x z_S) with lever l = r_h + R r_s.
struct MovingPlateTerms {
  Eigen::Vector3d x_S, z_S;
  Eigen::Vector3d lever, dlever;          // l and dl/d(delta)
  Eigen::Matrix<double, 3, 9> ju;         // d v_S / dy
  Eigen::Matrix<double, 3, 7> du_dq;      // d v_S / dq at fixed delta (for the Hessian)
  Eigen::Matrix<double, 3, 7> ddu_ddelta_dp;  // d2 v_S / d(delta) dp, p = (v_B, w_B, thrust)
  Eigen::Vector3d ddu_ddelta2;            // d2 v_S / d(delta)^2
  double g = 0.0;                         // g(v_S) = v_S,z sqrt(|v_S|^2 + eps^2)
  Eigen::Vector3d dg;
  Eigen::Matrix3d ddg;
};

MovingPlateTerms moving_plate_terms(const FlightModel::Plate& plate, const Eigen::Vector3d& v_B,
                                    const Eigen::Vector3d& w_B, const BackwashTerms& bw,
                                    double delta, double delta_rate, double eps2,
                                    bool second_order) {
  MovingPlateTerms t;
  const Eigen::Vector3d e0 = plate.r_BS0.col(0), e1 = plate.r_BS0.col(1), e2 = plate.r_BS0.col(2);
  const double c = std::cos(delta), s = std::sin(delta);
  t.x_S = c * e0 - s * e2;
  t.z_S = s * e0 + c * e2;
  // A fixed plate (in the wash) has its centre of pressure at r_h, as in plate_wrench.
  const Eigen::Vector3d r_s = plate.deflection_index >= 0 ? plate.r_s_S : Eigen::Vector3d::Zero();
  t.lever = plate.r_h_B + r_s.x() * t.x_S + r_s.y() * e1 + r_s.z() * t.z_S;
  t.dlever = -r_s.x() * t.z_S + r_s.z() * t.x_S;
  Eigen::Vector3d v_h = v_B + w_B.cross(plate.r_h_B);
  v_h.x() += plate.gamma * bw.value;
  const Eigen::Matrix3d skew_rh = skew(plate.r_h_B), skew_rs = skew(r_s);
  // For a matrix m with the rows of R' (or of its derivatives in delta): the value
  // m v_h + (m w_B) x r_s and its derivative over q = (v_B, w_B, bw).
  auto linear_part = [&](const Eigen::Matrix3d& m, Eigen::Vector3d* value,
                         Eigen::Matrix<double, 3, 7>* dq) {
    *value = m * v_h - skew_rs * (m * w_B);
    if (dq != nullptr) {
      dq->leftCols<3>() = m;
      dq->middleCols<3>(3) = -m * skew_rh - skew_rs * m;
      dq->col(6) = plate.gamma * m.col(0);
    }
  };
  // d v_S/dp from d v_S/dq: bw depends on p.
  auto to_p = [&](const Eigen::Matrix<double, 3, 7>& dq) {
    Eigen::Matrix<double, 3, 7> dp;
    dp.leftCols<6>() = dq.leftCols<6>();
    dp.col(6).setZero();
    dp.noalias() += dq.col(6) * bw.grad.transpose();
    return dp;
  };
  Eigen::Matrix3d rt, drt;  // R' and d(R')/d(delta), by rows
  rt.row(0) = t.x_S.transpose();
  rt.row(1) = e1.transpose();
  rt.row(2) = t.z_S.transpose();
  drt.row(0) = -t.z_S.transpose();
  drt.row(1).setZero();
  drt.row(2) = t.x_S.transpose();
  const Eigen::Vector3d k = Eigen::Vector3d::UnitY().cross(r_s);
  Eigen::Vector3d u, du_ddelta;
  Eigen::Matrix<double, 3, 7> ddelta_dq;
  linear_part(rt, &u, &t.du_dq);
  linear_part(drt, &du_ddelta, second_order ? &ddelta_dq : nullptr);
  u += delta_rate * k;
  t.ju.leftCols<7>() = to_p(t.du_dq);
  t.ju.col(7) = du_ddelta;
  t.ju.col(8) = k;
  const double n = std::sqrt(u.squaredNorm() + eps2);
  t.g = u.z() * n;
  t.dg = (u.z() / n) * u;
  t.dg.z() += n;
  if (second_order) {
    t.ddu_ddelta_dp = to_p(ddelta_dq);
    linear_part(-rt + Eigen::Vector3d::UnitY() * e1.transpose(), &t.ddu_ddelta2, nullptr);
    t.ddg = (u.z() / n) * Eigen::Matrix3d::Identity() - (u.z() / (n * n * n)) * u * u.transpose();
    t.ddg.col(2) += u / n;
    t.ddg.row(2) += u.transpose() / n;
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
  const Eigen::Vector3d v_B = x.segment<3>(ix::kVx), w_B = x.segment<3>(ix::kWx);
  const BackwashTerms bw = backwash_terms(p_.prop_position_B, eps2_, thrust_eps2_, disk_coeff_, v_B,
                                          w_B, xs[ix::kThrust], false);
  Eigen::Vector3d force(xs[ix::kThrust], 0.0, 0.0), moment = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, kNz> d_force = Eigen::Matrix<double, 3, kNz>::Zero();
  Eigen::Matrix<double, 3, kNz> d_moment = Eigen::Matrix<double, 3, kNz>::Zero();
  d_force(0, ix::kThrust) = 1.0;
  for (const Plate& plate : plates_) {
    if (!plate.needs_thrust_input()) {
      const FixedPlateTerms t = fixed_plate_terms(plate.r_BS0, plate.r_h_B, v_B, w_B, eps2_, false);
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
    // A moving or backwash-fed plate: F = f_n z_S, M = f_n (l x z_S), f_n = -rho S g(v_S).
    const bool actuated = plate.deflection_index >= 0;
    const double sg = plate.deflection_sign;
    const double delta = actuated ? sg * xs[plate.deflection_index] : 0.0;
    const double delta_rate = actuated ? sg * u(plate.deflection_index - ix::kAileron) : 0.0;
    const MovingPlateTerms t = moving_plate_terms(plate, v_B, w_B, bw, delta, delta_rate, eps2_, false);
    const double f_n = -plate.rho_s * t.g;
    const Eigen::Matrix<double, 1, 9> df_n = -plate.rho_s * t.dg.transpose() * t.ju;
    const Eigen::Vector3d m_dir = t.lever.cross(t.z_S);
    force += f_n * t.z_S;
    moment += f_n * m_dir;
    d_force.block<3, 6>(0, ix::kVx) += t.z_S * df_n.head<6>();
    d_moment.block<3, 6>(0, ix::kVx) += m_dir * df_n.head<6>();
    d_force.col(ix::kThrust) += df_n(6) * t.z_S;
    d_moment.col(ix::kThrust) += df_n(6) * m_dir;
    if (actuated) {
      // d/d(delta) of z_S is x_S, of l x z_S is l' x z_S + l x x_S.
      const Eigen::Vector3d dforce = df_n(7) * t.z_S + f_n * t.x_S;
      const Eigen::Vector3d dmoment =
          df_n(7) * m_dir + f_n * (t.dlever.cross(t.z_S) + t.lever.cross(t.x_S));
      const int xi = plate.deflection_index;
      const int ui = kNx + plate.deflection_index - ix::kAileron;
      d_force.col(xi) += sg * dforce;
      d_moment.col(xi) += sg * dmoment;
      d_force.col(ui) += (sg * df_n(8)) * t.z_S;
      d_moment.col(ui) += (sg * df_n(8)) * m_dir;
    }
  }

  // Gravity in B and its derivative over roll and pitch.
  const double g = p_.gravity;
  const double cr = std::cos(xs[ix::kRoll]), sr = std::sin(xs[ix::kRoll]);
  const double cp = std::cos(xs[ix::kPitch]), sp = std::sin(xs[ix::kPitch]);
  const Eigen::Vector3d g_B(g * sp, -g * cp * sr, -g * cp * cr);
  Eigen::Matrix<double, 3, 2> d_g;
  d_g << 0.0, g * cp, -g * cp * cr, g * sp * sr, g * cp * sr, g * sp * cr;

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

  // Position rate s = w_p . R_WB(e) v_B: bilinear, so second-order AD over the three Euler angles
  // only (R's entries), with the v_B terms read off R's first derivatives.
  if (w_p.squaredNorm() > 0.0) {
    const D2<3> roll = var2<3>(xs[ix::kRoll], 0), pitch = var2<3>(xs[ix::kPitch], 1),
                yaw = var2<3>(xs[ix::kYaw], 2);
    const Mat3<D2<3>> r = rotation_from_euler(roll, pitch, yaw);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const D2<3>& rij = r.m[i][j];
        const double wv = w_p(i) * xs[ix::kVx + j];
        for (int e = 0; e < 3; ++e) {
          const double cross = w_p(i) * rij.d[e].v;  // d2 s / d(angle e) d v_j
          (*hessian)(ix::kRoll + e, ix::kVx + j) += cross;
          (*hessian)(ix::kVx + j, ix::kRoll + e) += cross;
          for (int c = 0; c < 3; ++c) (*hessian)(ix::kRoll + e, ix::kRoll + c) += wv * rij.d[e].d[c];
        }
      }
    }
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

  const Eigen::Vector3d v_B = x.segment<3>(ix::kVx), w_B = x.segment<3>(ix::kWx);
  // Rigid-body terms in closed form: w_v . g_B(roll, pitch) - w_v . (w x v) - b . (w x J w).
  {
    const double g = p_.gravity;
    const double cr = std::cos(xs[ix::kRoll]), sr = std::sin(xs[ix::kRoll]);
    const double cp = std::cos(xs[ix::kPitch]), sp = std::sin(xs[ix::kPitch]);
    // g_B = (g sp, -g cp sr, -g cp cr); its second derivatives over (roll, pitch).
    const Eigen::Vector3d g_rr(0.0, g * cp * sr, g * cp * cr);
    const Eigen::Vector3d g_pp(-g * sp, g * cp * sr, g * cp * cr);
    const Eigen::Vector3d g_rp(0.0, g * sp * cr, -g * sp * sr);
    (*hessian)(ix::kRoll, ix::kRoll) += w_v.dot(g_rr);
    (*hessian)(ix::kPitch, ix::kPitch) += w_v.dot(g_pp);
    (*hessian)(ix::kRoll, ix::kPitch) += w_v.dot(g_rp);
    (*hessian)(ix::kPitch, ix::kRoll) += w_v.dot(g_rp);
    // -w_v . (w x v): d2/dv dw = -[w_v]x (rows v, columns w).
    const Eigen::Matrix3d sw = skew(w_v);
    hessian->block<3, 3>(ix::kVx, ix::kWx) -= sw;
    hessian->block<3, 3>(ix::kWx, ix::kVx) += sw;
    // -b . (w x J w): d2/dw2 = [b]x J - J' [b]x.
    const Eigen::Matrix3d sb = skew(b);
    hessian->block<3, 3>(ix::kWx, ix::kWx) += sb * p_.inertia - p_.inertia.transpose() * sb;
  }

  bool any_wash = false;
  for (const Plate& plate : plates_) any_wash = any_wash || plate.needs_thrust_input();
  BackwashTerms bw;
  if (any_wash) {
    bw = backwash_terms(p_.prop_position_B, eps2_, thrust_eps2_, disk_coeff_, v_B, w_B,
                        xs[ix::kThrust], true);
  }
  for (const Plate& plate : plates_) {
    if (!plate.needs_thrust_input()) {
      // s = a . F + b . M = c f_n with c = a . n + b . (r_h x n) constant: closed form.
      const FixedPlateTerms t = fixed_plate_terms(plate.r_BS0, plate.r_h_B, v_B, w_B, eps2_, true);
      const Eigen::Vector3d n_B = plate.r_BS0.col(2);
      const double c = a.dot(n_B) + b.dot(plate.r_h_B.cross(n_B));
      hessian->block<6, 6>(ix::kVx, ix::kVx) +=
          (-plate.rho_s * c) * (t.g_matrix.transpose() * t.ddg * t.g_matrix);
      continue;
    }
    // A moving or backwash-fed plate: s = a . F + b . M = -rho S g(v_S(y)) c(delta) with
    // c = a . z_S + b . (l x z_S). Over y = (v_B, w_B, thrust, delta, delta_rate):
    //   H_s = -rho S (c H_g + c' (e_d grad_g' + grad_g e_d') + c'' g e_d e_d'),
    //   H_g = J' g'' J + sum_i g'_i H(v_S,i),
    // where H(v_S,i) has the backwash's Hessian (through gamma bw), the delta-p cross terms and
    // the delta-delta term (v_S is linear in everything else).
    const bool actuated = plate.deflection_index >= 0;
    const double sg = plate.deflection_sign;
    const double delta = actuated ? sg * xs[plate.deflection_index] : 0.0;
    const double delta_rate = actuated ? sg * u(plate.deflection_index - ix::kAileron) : 0.0;
    const MovingPlateTerms t = moving_plate_terms(plate, v_B, w_B, bw, delta, delta_rate, eps2_, true);
    const int dim = actuated ? 9 : 7;
    Eigen::Matrix<double, 9, 9> hg;
    hg.noalias() = t.ju.transpose() * t.ddg * t.ju;
    hg.topLeftCorner<7, 7>() += t.dg.dot(t.du_dq.col(6)) * bw.hess;
    const double scale = -plate.rho_s;
    if (actuated) {
      const Eigen::Matrix<double, 1, 7> cross = t.dg.transpose() * t.ddu_ddelta_dp;
      hg.block<1, 7>(7, 0) += cross;
      hg.block<7, 1>(0, 7) += cross.transpose();
      hg(7, 7) += t.dg.dot(t.ddu_ddelta2);
      // c(delta) and its derivatives: z_S' = x_S, x_S' = -z_S, l'' = -(r_s,x x_S + r_s,z z_S).
      const Eigen::Vector3d& r_s = plate.r_s_S;
      const Eigen::Vector3d ddlever = -r_s.x() * t.x_S - r_s.z() * t.z_S;
      const double c = a.dot(t.z_S) + b.dot(t.lever.cross(t.z_S));
      const double dc = a.dot(t.x_S) + b.dot(t.dlever.cross(t.z_S) + t.lever.cross(t.x_S));
      const double ddc = -a.dot(t.z_S) + b.dot(ddlever.cross(t.z_S) + 2.0 * t.dlever.cross(t.x_S) -
                                               t.lever.cross(t.z_S));
      const Eigen::Matrix<double, 9, 1> grad_g = t.ju.transpose() * t.dg;
      Eigen::Matrix<double, 9, 9> hs = c * hg;
      hs.row(7) += dc * grad_g.transpose();
      hs.col(7) += dc * grad_g;
      hs(7, 7) += ddc * t.g;
      const int idx[9] = {ix::kVx, ix::kVy, ix::kVz, ix::kWx, ix::kWy, ix::kWz, ix::kThrust,
                          plate.deflection_index, kNx + plate.deflection_index - ix::kAileron};
      const double sign[9] = {1, 1, 1, 1, 1, 1, 1, sg, sg};
      for (int i = 0; i < dim; ++i) {
        for (int j = 0; j < dim; ++j) (*hessian)(idx[i], idx[j]) += scale * sign[i] * sign[j] * hs(i, j);
      }
    } else {
      // Backwash-fed fixed plate: c is constant.
      const Eigen::Vector3d n_B = plate.r_BS0.col(2);
      const double c = a.dot(n_B) + b.dot(plate.r_h_B.cross(n_B));
      for (int i = 0; i < 7; ++i) {
        const int zi = i < 6 ? ix::kVx + i : ix::kThrust;
        for (int j = 0; j < 7; ++j) {
          const int zj = j < 6 ? ix::kVx + j : ix::kThrust;
          (*hessian)(zi, zj) += scale * c * hg(i, j);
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
