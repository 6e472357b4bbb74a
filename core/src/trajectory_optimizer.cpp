#include "wingswarm/core/trajectory_optimizer.hpp"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

#include <Eigen/Geometry>
#include <time.h>

#include <algorithm>
#include <array>
#include <optional>
#include <set>
#include <random>
#include <cmath>
#include <stdexcept>

#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/kkt_ldl.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::core {

namespace {

constexpr int kNv = 2 * kNz + 1;  // variables of one interval: z_k, z_{k+1}, h
// The final box's entries that are elastic with PlannerSettings::final_box_penalty: position and
// Euler angles (the others are loose).
constexpr int kElastic = 6;

// One elastic row: lo <= z[var] - e+ + e- <= hi, with slacks e+, e- >= 0 costing `weight` each.
struct ElasticRow {
  int var = 0;
  double lo = 0.0, hi = 0.0, weight = 0.0;
  bool final_box = false;  // of the final box (else a position bound)
};
using IntervalMatrix = Eigen::Matrix<double, kNv, kNv>;
using ZMatrix = Eigen::Matrix<double, kNz, kNz>;

// One trajectory-obstacle row.
struct CollisionRow {
  int knot = 0;             // own knot k
  AgentId peer = 0;
  int peer_knot = -1;       // kWindow: the peer's knot l; kInterpolated: -1
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // kHalfSpace: unit normal, from the guess
  bool recovery = false;    // the peer is inside the separation: the row asks for an opening gap
};

// The opening gap asked of a peer inside the separation: c0 + c1 t + c2 t^2, t = k h.
struct Recovery {
  double c0 = 0.0, c1 = 0.0, c2 = 0.0;
};

// Structural nonzeros of the model's Jacobian [A B] and of the Hessian of w'f, found by
// evaluating them at a few seeded random points (a structural zero of this code is exactly 0.0 at
// every point; a true nonzero is not 0.0 at random points).
struct ModelPattern {
  Eigen::Matrix<int, kNx, kNz> jac = Eigen::Matrix<int, kNx, kNz>::Zero();
  Eigen::Matrix<int, kNz, kNz> hess = Eigen::Matrix<int, kNz, kNz>::Zero();
};

ModelPattern model_pattern(const FlightModel& model) {
  ModelPattern p;
  std::mt19937_64 rng(20261212);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (int trial = 0; trial < 4; ++trial) {
    StateVector x, w;
    InputVector u;
    for (int i = 0; i < kNx; ++i) {
      x(i) = d(rng);
      w(i) = d(rng);
    }
    x(ix::kVx) += 4.0;
    x(ix::kThrust) = 0.5 + 0.4 * d(rng);
    for (int i = 0; i < kNu; ++i) u(i) = d(rng);
    StateVector xdot;
    StateMatrix a;
    InputMatrix b;
    model.linearize(x, u, &xdot, &a, &b);
    Eigen::Matrix<double, kNx, kNz> j;
    j << a, b;
    ZMatrix h;
    model.weighted_hessian(x, u, w, &h);
    p.jac = p.jac.cwiseMax((j.array() != 0.0).cast<int>().matrix());
    p.hess = p.hess.cwiseMax((h.array() != 0.0).cast<int>().matrix());
  }
  return p;
}

}  // namespace

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kSolved: return "solved";
    case SolveStatus::kAcceptable: return "acceptable";
    case SolveStatus::kInfeasible: return "infeasible";
    case SolveStatus::kBudgetExceeded: return "budget exceeded";
    case SolveStatus::kFailed: return "failed";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// Settings.

PlannerSettings PlannerSettings::defaults(const AircraftParameters& aircraft) {
  PlannerSettings s;
  // Running cost: attitude, airspeed and rates near the reference; small input effort.
  s.q << 0, 0, 0, 2, 2, 0, 0.1, 0.1, 0.1, 0, 2, 2, 2, 0.2, 0.2, 0.2;
  s.r << 0.01, 0.01, 0.01, 1.0;
  // Terminal cost, as the reference's TVLQR Q_f: position and Euler 100, the rest 1.
  s.q_final << 100, 100, 100, 100, 100, 100, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1;
  s.initial_box = StateVector::Constant(0.02);
  // Terminal box of the reference: position, Euler, loose surfaces and thrust, velocity, rates.
  s.final_box << 0.1, 0.1, 0.2, 0.5, 1.0, 0.2, 100, 100, 100, 100, 3, 3, 0.5, 2, 2, 2;
  const double dl = aircraft.deflection_limit;
  s.x_min << -1e3, -1e3, -1e3, -3.0, -1.2, -1e3, -dl, -dl, -dl, 0.0, -3.0, -5.0, -8.0, -8.0, -8.0, -8.0;
  s.x_max << 1e3, 1e3, 1e3, 3.0, 1.2, 1e3, dl, dl, dl, aircraft.max_thrust(), 12.0, 5.0, 8.0, 8.0, 8.0, 8.0;
  const double rl = aircraft.surface_rate_limit;
  s.u_min << -rl, -rl, -rl, 0.0;
  s.u_max << rl, rl, rl, 1.0;
  return s;
}

void PlannerSettings::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("planner settings: " + what); };
  if (intervals < 1 || intervals + 1 > static_cast<int>(kMaxPlanKnots)) {
    fail("intervals must be in [1, " + std::to_string(kMaxPlanKnots - 1) + "]");
  }
  if (!(h_min > 0.0 && h_max >= h_min)) fail("need 0 < h_min <= h_max");
  if ((q.array() < 0).any() || (r.array() < 0).any() || (q_final.array() < 0).any()) {
    fail("weights must not be negative");
  }
  if ((initial_box.array() < 0).any() || (final_box.array() < 0).any()) fail("boxes must not be negative");
  if ((x_min.array() > x_max.array()).any() || (u_min.array() > u_max.array()).any()) {
    fail("a lower bound exceeds its upper bound");
  }
  if (!(separation >= 0.0)) fail("separation must not be negative");
  if (!(final_box_penalty >= 0.0)) fail("final_box_penalty must not be negative");
  if (!(position_bound_penalty >= 0.0) || !(elastic_bound_margin >= 0.0)) {
    fail("position_bound_penalty and elastic_bound_margin must not be negative");
  }
  if (!(separation_recovery_acceleration >= 0.0)) {
    fail("separation_recovery_acceleration must not be negative");
  }
  if (!(pairing_window > 0.0)) fail("pairing_window must be positive");
  if (max_iterations < 1) fail("max_iterations must be >= 1");
  if (!(cpu_time_budget > 0.0) || wall_time_budget < 0.0) fail("budgets must be positive");
}

PlannerSettings load_planner_settings(const std::string& path, const AircraftParameters& aircraft) {
  const ConfigNode root = ConfigNode::load_file(path);
  PlannerSettings s = PlannerSettings::defaults(aircraft);
  root.expect_only({"intervals", "h_min", "h_max", "q", "r", "q_final", "initial_box", "final_box",
                    "final_box_penalty", "position_bound_penalty", "elastic_bound_margin",
                    "x_min", "x_max", "u_min", "u_max", "separation", "separation_recovery_acceleration",
                    "pairing", "pairing_window",
                    "collision_form",
                    "own_speed_bound", "acceleration_bound", "broad_phase_slack",
                    "max_iterations", "cpu_time_budget", "wall_time_budget", "tolerance",
                    "constraint_tolerance", "acceptable_tolerance", "acceptable_objective_change",
                    "warm_start_mu_init", "linear_solver"});
  s.intervals = root.integer_in_or("intervals", 1, static_cast<int>(kMaxPlanKnots) - 1, s.intervals);
  s.h_min = root.number_in_or("h_min", 1e-5, 1.0, s.h_min);
  s.h_max = root.number_in_or("h_max", 1e-5, 1.0, s.h_max);
  auto vec16 = [&](const char* key, StateVector* v) {
    if (root.has(key)) *v = root.vector(key, kNx);
  };
  auto vec4 = [&](const char* key, InputVector* v) {
    if (root.has(key)) *v = root.vector(key, kNu);
  };
  vec16("q", &s.q);
  vec4("r", &s.r);
  vec16("q_final", &s.q_final);
  vec16("initial_box", &s.initial_box);
  vec16("final_box", &s.final_box);
  vec16("x_min", &s.x_min);
  vec16("x_max", &s.x_max);
  vec4("u_min", &s.u_min);
  vec4("u_max", &s.u_max);
  s.separation = root.number_in_or("separation", 0.0, 100.0, s.separation);
  s.final_box_penalty = root.number_in_or("final_box_penalty", 0.0, 1e9, s.final_box_penalty);
  s.position_bound_penalty =
      root.number_in_or("position_bound_penalty", 0.0, 1e9, s.position_bound_penalty);
  s.elastic_bound_margin = root.number_in_or("elastic_bound_margin", 0.0, 1e3, s.elastic_bound_margin);
  s.separation_recovery_acceleration = root.number_in_or(
      "separation_recovery_acceleration", 0.0, 100.0, s.separation_recovery_acceleration);
  // An enumerated setting: one of `names`, mapped to the value at the same place in `values`.
  auto choice = [&](const char* key, std::initializer_list<const char*> names, auto values,
                    auto* out) {
    if (!root.has(key)) return;
    const std::string v = root.string(key);
    std::string list;
    std::size_t i = 0;
    for (const char* name : names) {
      if (v == name) {
        *out = values[i];
        return;
      }
      list += (i++ == 0 ? "" : ", ") + std::string(name);
    }
    root[key].fail(std::string(key) + " must be one of " + list);
  };
  choice("pairing", {"interpolated", "window"},
         std::array{CollisionPairing::kInterpolated, CollisionPairing::kWindow}, &s.pairing);
  s.pairing_window = root.number_in_or("pairing_window", 1e-3, 1e9, s.pairing_window);
  choice("collision_form", {"auto", "half_space", "sphere"},
         std::array{CollisionForm::kAuto, CollisionForm::kHalfSpace, CollisionForm::kSphere},
         &s.collision_form);
  s.own_speed_bound = root.number_in_or("own_speed_bound", 0.0, 100.0, s.own_speed_bound);
  s.acceleration_bound = root.number_in_or("acceleration_bound", 0.0, 1000.0, s.acceleration_bound);
  s.broad_phase_slack = root.number_in_or("broad_phase_slack", 0.0, 100.0, s.broad_phase_slack);
  s.max_iterations = root.integer_in_or("max_iterations", 1, 100000, s.max_iterations);
  s.cpu_time_budget = root.number_in_or("cpu_time_budget", 1e-3, 1e4, s.cpu_time_budget);
  s.wall_time_budget = root.number_in_or("wall_time_budget", 0.0, 1e4, s.wall_time_budget);
  s.tolerance = root.number_in_or("tolerance", 1e-12, 1.0, s.tolerance);
  s.constraint_tolerance = root.number_in_or("constraint_tolerance", 1e-12, 1.0, s.constraint_tolerance);
  s.acceptable_tolerance = root.number_in_or("acceptable_tolerance", 1e-12, 1.0, s.acceptable_tolerance);
  s.acceptable_objective_change =
      root.number_in_or("acceptable_objective_change", 1e-12, 1.0, s.acceptable_objective_change);
  s.warm_start_mu_init = root.number_in_or("warm_start_mu_init", 1e-12, 1.0, s.warm_start_mu_init);
  choice("linear_solver", {"structured", "mumps"},
         std::array{LinearSolver::kStructured, LinearSolver::kMumps}, &s.linear_solver);
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path + ": " + e.what());
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// The NLP.

class TrajectoryNlp : public Ipopt::TNLP {
 public:
  TrajectoryNlp(const FlightModel& model, const ModelPattern& pattern, const PlannerSettings& s,
                const PlanningProblem& p, const WarmStart* warm, Clock clock, double start_time,
                std::set<std::pair<int, AgentId>> forced = {})
      : model_(model), pattern_(pattern), s_(s), p_(p), warm_(warm), clock_(std::move(clock)),
        start_time_(start_time), forced_(std::move(forced)) {
    n_knots_ = s_.intervals + 1;
    h_index_ = kNz * n_knots_;
    slack_index_ = h_index_ + 1;
    goal_ = p_.x_goal;
    goal_(ix::kYaw) = unwrap_angle(goal_(ix::kYaw), p_.x_start(ix::kYaw));
    build_elastic_rows();
    n_ = kNz * n_knots_ + 1 + 2 * static_cast<int>(elastic_.size());
    build_hard_bounds();
    build_guess();
    build_collision_rows();
    build_interval_patterns();
    build_hessian_structure();
    for (int i = 0; i < kNz; ++i) {
      if (pattern_.hess.row(i).any()) hess_active_.push_back(i);
    }
    knot_f_.resize(static_cast<std::size_t>(n_knots_));
    knot_a_.resize(static_cast<std::size_t>(n_knots_));
    knot_b_.resize(static_cast<std::size_t>(n_knots_));
    mid_x_.resize(static_cast<std::size_t>(s_.intervals));
    mid_u_.resize(static_cast<std::size_t>(s_.intervals));
    mid_f_.resize(static_cast<std::size_t>(s_.intervals));
    mid_a_.resize(static_cast<std::size_t>(s_.intervals));
    mid_b_.resize(static_cast<std::size_t>(s_.intervals));
  }

  int peers_considered() const { return static_cast<int>(peers_.size()); }
  int recovering_peers() const { return static_cast<int>(recovery_.size()); }
  /// The final multipliers of the trajectory-obstacle rows, by (own knot, peer).
  std::map<std::pair<int, AgentId>, double> collision_multipliers() const {
    std::map<std::pair<int, AgentId>, double> out;
    if (!interpolated() || lambda_.size() == 0) return out;
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      out[{rows_[r].knot, rows_[r].peer}] = lambda_(kNx * s_.intervals + static_cast<Eigen::Index>(r));
    }
    return out;
  }
  int collision_rows() const { return static_cast<int>(rows_.size()); }
  const Eigen::VectorXd& solution() const { return solution_; }
  const Eigen::VectorXd& lambda() const { return lambda_; }
  const Eigen::VectorXd& z_lower() const { return zl_; }
  const Eigen::VectorXd& z_upper() const { return zu_; }
  bool stopped_by_budget() const { return stopped_by_budget_; }
  bool stalled() const { return stalled_; }
  bool cancelled() const { return cancelled_; }
  bool deadline_hit() const { return deadline_hit_; }
  double final_cost() const { return final_cost_; }
  double final_box_excess() const { return final_box_excess_; }
  double bound_excess() const { return bound_excess_; }
  const Eigen::VectorXd& guess() const { return guess_; }

  // Position of own knot k must clear peer at time t: squared-distance constraint value and
  // derivatives are computed in eval_g / eval_jac_g / eval_h.

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = n_;
    m = goal_row0() + static_cast<int>(elastic_.size());
    nnz_jac = static_cast<int>(jac_entries_.size()) * s_.intervals + jac_collision_nnz() +
              3 * static_cast<int>(elastic_.size());
    nnz_h = static_cast<Ipopt::Index>(hess_rows_.size());
    style = TNLP::C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    (void)n;
    for (int i = 0; i < kNz * n_knots_; ++i) {
      x_l[i] = hard_lo_(i);
      x_u[i] = hard_hi_(i);
    }
    x_l[h_index_] = s_.h_min;
    x_u[h_index_] = s_.h_max;
    for (int i = slack_index_; i < n; ++i) {
      x_l[i] = 0.0;
      x_u[i] = 2e19;
    }
    for (int j = 0; j < m; ++j) {
      const bool defect = j < kNx * s_.intervals;
      g_l[j] = 0.0;
      g_u[j] = defect ? 0.0 : 2e19;
    }
    for (std::size_t e = 0; e < elastic_.size(); ++e) {
      g_l[goal_row0() + static_cast<int>(e)] = elastic_[e].lo;
      g_u[goal_row0() + static_cast<int>(e)] = elastic_[e].hi;
    }
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override {
    if (init_x) {
      for (int i = 0; i < n; ++i) x[i] = guess_(i);
    }
    // (the guess's slacks are those that meet the elastic rows at its end knot)
    const bool use_warm = warm_ != nullptr && warm_->valid && warm_->intervals == s_.intervals;
    if (init_z) {
      for (int i = 0; i < n; ++i) {
        z_L[i] = 1e-4;
        z_U[i] = 1e-4;
      }
      if (use_warm) {
        // Interior knots take the multipliers of the knot `shift` later; the start and goal
        // knots keep their own (their box bounds stay the active ones).
        const int shift = multiplier_shift_knots();
        for (int k = 0; k < n_knots_; ++k) {
          const int last = n_knots_ - 1;
          const int src = (k == 0 || k == last) ? k : std::min(k + shift, last - 1);
          for (int i = 0; i < kNz; ++i) {
            z_L[kNz * k + i] = std::max(1e-8, warm_->z_lower(kNz * src + i));
            z_U[kNz * k + i] = std::max(1e-8, warm_->z_upper(kNz * src + i));
          }
        }
        z_L[h_index_] = std::max(1e-8, warm_->z_lower(h_index_));
        z_U[h_index_] = std::max(1e-8, warm_->z_upper(h_index_));
        for (int i = slack_index_; i < n && i < warm_->z_lower.size(); ++i) {
          z_L[i] = std::max(1e-8, warm_->z_lower(i));
          z_U[i] = std::max(1e-8, warm_->z_upper(i));
        }
      }
    }
    if (init_lambda) {
      for (int j = 0; j < m; ++j) lambda[j] = 0.0;
      if (use_warm) {
        const int shift = multiplier_shift_knots();
        for (int k = 0; k < s_.intervals; ++k) {
          const int src = std::min(k + shift, s_.intervals - 1);
          for (int i = 0; i < kNx; ++i) lambda[kNx * k + i] = warm_->lambda_defects(kNx * src + i);
        }
        // Trajectory-obstacle rows: the multiplier of the same peer `shift` knots later.
        if (interpolated()) {
          for (std::size_t r = 0; r < rows_.size(); ++r) {
            const int src = std::min(rows_[r].knot + shift, s_.intervals);
            if (auto it = warm_->lambda_collision.find({src, rows_[r].peer});
                it != warm_->lambda_collision.end()) {
              lambda[kNx * s_.intervals + static_cast<int>(r)] = it->second;
            }
          }
        }
      }
    }
    return true;
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj) override {
    (void)n;
    (void)new_x;
    obj = cost(x);
    return std::isfinite(obj);
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x,
                   Ipopt::Number* grad) override {
    (void)new_x;
    for (int i = 0; i < n; ++i) grad[i] = 0.0;
    for (int k = 0; k < n_knots_; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k);
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx);
      if (k < s_.intervals) {
        const StateVector gx = 2.0 * s_.q.cwiseProduct(xk - p_.x_ref);
        const InputVector gu = 2.0 * s_.r.cwiseProduct(uk - p_.u_ref);
        for (int i = 0; i < kNx; ++i) grad[kNz * k + i] = gx(i);
        for (int i = 0; i < kNu; ++i) grad[kNz * k + kNx + i] = gu(i);
      } else {
        const StateVector gx = 2.0 * s_.q_final.cwiseProduct(xk - goal_);
        for (int i = 0; i < kNx; ++i) grad[kNz * k + i] = gx(i);
      }
    }
    for (std::size_t e = 0; e < elastic_.size(); ++e) {
      grad[slack_index_ + 2 * static_cast<int>(e)] = elastic_[e].weight;
      grad[slack_index_ + 2 * static_cast<int>(e) + 1] = elastic_[e].weight;
    }
    return true;
  }

  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
              Ipopt::Number* g) override {
    (void)n;
    (void)m;
    (void)new_x;  // the cache compares x itself (Ipopt's derivative checker does not flag new points)
    if (!ensure_values(x)) return false;
    const double h = x[h_index_];
    for (int k = 0; k < s_.intervals; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k), xk1(x + kNz * (k + 1));
      const StateVector d = xk - xk1 + (h / 6.0) * (knot_f_[k] + 4.0 * mid_f_[k] + knot_f_[k + 1]);
      for (int i = 0; i < kNx; ++i) g[kNx * k + i] = d(i);
    }
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      g[kNx * s_.intervals + static_cast<int>(r)] = collision_value(rows_[r], x);
    }
    for (std::size_t e = 0; e < elastic_.size(); ++e) {
      const int i = static_cast<int>(e);
      g[goal_row0() + i] = x[elastic_[e].var] - x[slack_index_ + 2 * i] + x[slack_index_ + 2 * i + 1];
    }
    return true;
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
                  Ipopt::Index nele, Ipopt::Index* irow, Ipopt::Index* jcol,
                  Ipopt::Number* values) override {
    (void)n;
    (void)m;
    (void)nele;
    if (values == nullptr) {
      int e = 0;
      for (int k = 0; k < s_.intervals; ++k) {
        for (const auto& [i, c] : jac_entries_) {
          irow[e] = kNx * k + i;
          jcol[e] = interval_var(k, c);
          ++e;
        }
      }
      for (std::size_t r = 0; r < rows_.size(); ++r) {
        const int row = kNx * s_.intervals + static_cast<int>(r);
        for (int c = 0; c < 3; ++c) {
          irow[e] = row;
          jcol[e] = kNz * rows_[r].knot + ix::kPx + c;
          ++e;
        }
        if (interpolated()) {
          irow[e] = row;
          jcol[e] = h_index_;
          ++e;
        }
      }
      for (std::size_t r = 0; r < elastic_.size(); ++r) {
        const int i = static_cast<int>(r);
        for (int c : {elastic_[r].var, slack_index_ + 2 * i, slack_index_ + 2 * i + 1}) {
          irow[e] = goal_row0() + i;
          jcol[e] = c;
          ++e;
        }
      }
      return true;
    }
    (void)new_x;  // the cache compares x itself (Ipopt's derivative checker does not flag new points)
    if (!ensure_jacobians(x)) return false;
    const double h = x[h_index_];
    int e = 0;
    for (int k = 0; k < s_.intervals; ++k) {
      Eigen::Matrix<double, kNx, kNv> d;
      defect_jacobian(k, h, &d);
      for (const auto& [i, c] : jac_entries_) values[e++] = d(i, c);
    }
    for (const CollisionRow& row : rows_) {
      Eigen::Vector3d dp;
      double dh = 0.0;
      collision_gradient(row, x, &dp, &dh);
      for (int c = 0; c < 3; ++c) values[e++] = dp(c);
      if (interpolated()) values[e++] = dh;
    }
    for (std::size_t r = 0; r < elastic_.size(); ++r) {
      values[e++] = 1.0;
      values[e++] = -1.0;
      values[e++] = 1.0;
    }
    return true;
  }

  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor,
              Ipopt::Index m, const Ipopt::Number* lambda, bool new_lambda, Ipopt::Index nele,
              Ipopt::Index* irow, Ipopt::Index* jcol, Ipopt::Number* values) override {
    (void)n;
    (void)m;
    (void)new_lambda;
    if (values == nullptr) {
      for (int e = 0; e < nele; ++e) {
        irow[e] = hess_rows_[static_cast<std::size_t>(e)];
        jcol[e] = hess_cols_[static_cast<std::size_t>(e)];
      }
      return true;
    }
    (void)new_x;  // the cache compares x itself (Ipopt's derivative checker does not flag new points)
    if (!ensure_jacobians(x)) return false;
    for (int e = 0; e < nele; ++e) values[e] = 0.0;
    const double h = x[h_index_];
    std::vector<StateVector> knot_w(static_cast<std::size_t>(n_knots_), StateVector::Zero());

    for (int k = 0; k < s_.intervals; ++k) {
      const Eigen::Map<const StateVector> lam(lambda + kNx * k);
      IntervalMatrix hi = IntervalMatrix::Zero();
      Eigen::Matrix<double, kNz, kNv> mm;
      midpoint_jacobian(k, h, &mm);
      Eigen::Matrix<double, kNx, kNz> jc;
      jc << mid_a_[k], mid_b_[k];
      // 4h/6 lambda' f(z_c): M' H_f(z_c) M, over the rows and columns of H_f that can be nonzero
      // (positions and throttle never are), lower triangle only (scatter_interval reads no more).
      ZMatrix hc;
      model_.weighted_hessian(mid_x_[k], mid_u_[k], (4.0 * h / 6.0) * lam, &hc);
      const int na = static_cast<int>(hess_active_.size());
      Eigen::Matrix<double, Eigen::Dynamic, kNv, 0, kNz, kNv> ma(na, kNv), tm(na, kNv);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kNz, kNz> ha(na, na);
      for (int i = 0; i < na; ++i) {
        ma.row(i) = mm.row(hess_active_[i]);
        for (int j = 0; j < na; ++j) ha(i, j) = hc(hess_active_[i], hess_active_[j]);
      }
      tm.noalias() = ha * ma;
      hi.triangularView<Eigen::Lower>() += ma.transpose() * tm;
      // Gradient of phi = lambda' f(z_c) over the interval's variables, and its x_c part g.
      const Eigen::Matrix<double, kNz, 1> jcl = jc.transpose() * lam;
      const Eigen::Matrix<double, kNv, 1> grad_phi = mm.transpose() * jcl;
      const StateVector g = jcl.head<kNx>();
      // (4/6) (e_h grad' + grad e_h').
      hi.row(kNv - 1) += (4.0 / 6.0) * grad_phi.transpose();
      hi.col(kNv - 1) += (4.0 / 6.0) * grad_phi;
      // Cross terms between h and the knots: from h/6 lambda' f_k, h/6 lambda' f_{k+1}, and the
      // h/8 (f_k - f_{k+1}) inside x_c.
      Eigen::Matrix<double, kNx, kNz> jk, jk1;
      jk << knot_a_[k], knot_b_[k];
      jk1 << knot_a_[k + 1], knot_b_[k + 1];
      const Eigen::Matrix<double, 1, kNz> cross_k =
          (lam / 6.0 + (h / 12.0) * g).transpose() * jk;
      const Eigen::Matrix<double, 1, kNz> cross_k1 =
          (lam / 6.0 - (h / 12.0) * g).transpose() * jk1;
      hi.block<1, kNz>(kNv - 1, 0) += cross_k;
      hi.block<kNz, 1>(0, kNv - 1) += cross_k.transpose();
      hi.block<1, kNz>(kNv - 1, kNz) += cross_k1;
      hi.block<kNz, 1>(kNz, kNv - 1) += cross_k1.transpose();
      knot_w[static_cast<std::size_t>(k)] += (h / 6.0) * lam + (h * h / 12.0) * g;
      knot_w[static_cast<std::size_t>(k + 1)] += (h / 6.0) * lam - (h * h / 12.0) * g;
      scatter_interval(k, hi, values);
    }
    // Knot Hessians of the weighted dynamics plus the cost.
    for (int k = 0; k < n_knots_; ++k) {
      ZMatrix hk;
      const Eigen::Map<const StateVector> xk(x + kNz * k);
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx);
      model_.weighted_hessian(xk, uk, knot_w[static_cast<std::size_t>(k)], &hk);
      if (k < s_.intervals) {
        hk.diagonal().head<kNx>() += 2.0 * obj_factor * s_.q;
        hk.diagonal().tail<kNu>() += 2.0 * obj_factor * s_.r;
      } else {
        hk.diagonal().head<kNx>() += 2.0 * obj_factor * s_.q_final;
      }
      scatter_knot(k, hk, values);
    }
    // Trajectory-obstacle rows.
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      const double mu = lambda[kNx * s_.intervals + static_cast<int>(r)];
      if (mu == 0.0) continue;
      collision_hessian(rows_[r], x, mu, values);
    }
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iteration, Ipopt::Number,
                             Ipopt::Number inf_pr, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    if (clock_ && s_.wall_time_budget > 0.0 && clock_() - start_time_ > s_.wall_time_budget) {
      stopped_by_budget_ = true;
      return false;
    }
    if (p_.cancel != nullptr && p_.cancel->load(std::memory_order_relaxed)) {
      cancelled_ = true;
      return false;
    }
    if (clock_ && std::isfinite(p_.deadline) && clock_() >= p_.deadline) {
      stopped_by_budget_ = deadline_hit_ = true;
      return false;
    }
    if (iteration == 0 && mode == Ipopt::RegularMode) initial_infeasibility_ = inf_pr;
    if (p_.stall_iterations > 0 && iteration >= p_.stall_iterations && !stall_checked_) {
      stall_checked_ = true;
      if (mode == Ipopt::RestorationPhaseMode ||
          (inf_pr > p_.stall_fraction * initial_infeasibility_ && inf_pr > s_.constraint_tolerance)) {
        stopped_by_budget_ = stalled_ = true;
        return false;
      }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    zl_ = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    zu_ = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    lambda_ = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    final_cost_ = obj;
  }

  // Builds the plan from a solution vector (also evaluates knot rates); false if not finite.
  bool make_plan(const Eigen::VectorXd& z, HermiteTrajectory* plan, double* max_defect,
                 double* min_margin) {
    if (!z.allFinite()) return false;
    invalidate();
    if (!ensure_values(z.data())) return false;
    const double h = z(h_index_);
    std::vector<StateVector> xs, fs;
    std::vector<InputVector> us;
    for (int k = 0; k < n_knots_; ++k) {
      xs.push_back(z.segment<kNx>(kNz * k));
      us.push_back(z.segment<kNu>(kNz * k + kNx));
      fs.push_back(knot_f_[k]);
    }
    *max_defect = 0.0;
    for (int k = 0; k < s_.intervals; ++k) {
      const StateVector d = xs[k] - xs[k + 1] + (h / 6.0) * (fs[k] + 4.0 * mid_f_[k] + fs[k + 1]);
      *max_defect = std::max(*max_defect, d.cwiseAbs().maxCoeff());
    }
    *min_margin = std::numeric_limits<double>::infinity();
    for (const CollisionRow& row : rows_) *min_margin = std::min(*min_margin, collision_value(row, z.data()));
    final_box_excess_ = bound_excess_ = 0.0;
    for (const ElasticRow& r : elastic_) {
      const double out = std::max(z(r.var) - r.hi, r.lo - z(r.var));
      double& excess = r.final_box ? final_box_excess_ : bound_excess_;
      excess = std::max(excess, out);
    }
    *plan = HermiteTrajectory(p_.t0, h, std::move(xs), std::move(us), std::move(fs));
    return true;
  }

 private:
  bool interpolated() const { return s_.pairing == CollisionPairing::kInterpolated; }
  // Rows: the defects, the trajectory-obstacle rows, then the elastic rows.
  int goal_row0() const { return kNx * s_.intervals + static_cast<int>(rows_.size()); }
  int jac_collision_nnz() const { return static_cast<int>(rows_.size()) * (interpolated() ? 4 : 3); }
  int interval_var(int k, int c) const { return c < 2 * kNz ? kNz * k + c : h_index_; }
  int multiplier_shift_knots() const {
    if (warm_ == nullptr || !(warm_->h > 0.0)) return 0;
    return std::max(0, static_cast<int>(std::lround(p_.multiplier_shift / warm_->h)));
  }

  double cost(const Ipopt::Number* x) const {
    double c = 0.0;
    for (int k = 0; k < n_knots_; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k);
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx);
      if (k < s_.intervals) {
        c += (xk - p_.x_ref).cwiseAbs2().dot(s_.q) + (uk - p_.u_ref).cwiseAbs2().dot(s_.r);
      } else {
        c += (xk - goal_).cwiseAbs2().dot(s_.q_final);
      }
    }
    for (std::size_t e = 0; e < elastic_.size(); ++e) {
      c += elastic_[e].weight * (x[slack_index_ + 2 * e] + x[slack_index_ + 2 * e + 1]);
    }
    return c;
  }

  // The elastic rows: the final box's position and attitude entries (final_box_penalty), and the
  // position bounds of every knot after the first on each axis where the start lies within
  // elastic_bound_margin of a bound (position_bound_penalty): a plane thrown, blown or flown
  // past a bound cannot be back inside it at the next knot, and hard bounds would leave it no
  // plan at all, where an elastic one returns the plan that turns back soonest.
  void build_elastic_rows() {
    const int last = kNz * s_.intervals;
    if (s_.final_box_penalty > 0.0) {
      for (int i = 0; i < kElastic; ++i) {
        elastic_.push_back({last + i, goal_(i) - s_.final_box(i), goal_(i) + s_.final_box(i),
                            s_.final_box_penalty, true});
      }
    }
    if (s_.position_bound_penalty <= 0.0) return;
    for (int a = 0; a < 3; ++a) {
      const int i = ix::kPx + a;
      const double x = p_.x_start(i);
      if (x > s_.x_min(i) + s_.elastic_bound_margin && x < s_.x_max(i) - s_.elastic_bound_margin) continue;
      for (int k = 1; k < n_knots_; ++k) {
        elastic_.push_back({kNz * k + i, s_.x_min(i), s_.x_max(i), s_.position_bound_penalty, false});
      }
    }
  }

  // Hard bounds of the knots' variables: the start box for knot 0 (the plane is where it is, even
  // outside the state bounds), the state and input bounds, the final box at the last knot; an
  // entry with an elastic row has that row instead.
  void build_hard_bounds() {
    hard_lo_.resize(kNz * n_knots_);
    hard_hi_.resize(kNz * n_knots_);
    for (int k = 0; k < n_knots_; ++k) {
      for (int i = 0; i < kNx; ++i) {
        double lo = s_.x_min(i), hi = s_.x_max(i);
        if (k == 0) {
          lo = p_.x_start(i) - s_.initial_box(i);
          hi = p_.x_start(i) + s_.initial_box(i);
        } else if (k == n_knots_ - 1) {
          lo = std::max(lo, goal_(i) - s_.final_box(i));
          hi = std::min(hi, goal_(i) + s_.final_box(i));
        }
        hard_lo_(kNz * k + i) = lo;
        hard_hi_(kNz * k + i) = hi;
      }
      for (int i = 0; i < kNu; ++i) {
        hard_lo_(kNz * k + kNx + i) = s_.u_min(i);
        hard_hi_(kNz * k + kNx + i) = s_.u_max(i);
      }
    }
    // Final-box rows leave the state bounds on their entry, position-bound rows (after them, also
    // on x_N) nothing.
    for (const ElasticRow& r : elastic_) {
      const int i = r.var % kNz;
      hard_lo_(r.var) = r.final_box ? s_.x_min(i) : -2e19;
      hard_hi_(r.var) = r.final_box ? s_.x_max(i) : 2e19;
    }
  }

  // Initial guess: the given trajectory re-sampled on this grid, or a straight line.
  void build_guess() {
    guess_.resize(n_);
    double h = std::clamp(p_.h_guess, s_.h_min, s_.h_max);
    if (p_.initial_guess != nullptr && !p_.initial_guess->empty()) {
      const HermiteTrajectory& g = *p_.initial_guess;
      h = std::clamp(g.time_step(), s_.h_min, s_.h_max);
      // Sample the guess at this problem's knot times; beyond its end, fly the model on from its
      // last knot with its last input held, so that the tail's defects start near zero.
      // (surfaces held where they are, not moving at their last rate, which would drive them past
      // their limits; throttle held).
      StateVector tail = g.knot_states().back();
      double tail_time = g.end_time();
      InputVector tail_input = g.knot_inputs().back();
      tail_input.head<3>().setZero();
      for (int k = 0; k < n_knots_; ++k) {
        const double t = p_.t0 + h * k;
        StateVector xk;
        if (t <= tail_time) {
          xk = g.state(t);
        } else {
          tail = rk4_integrate(model_, tail, tail_input, t - tail_time, 0.01);
          tail_time = t;
          xk = tail;
        }
        if (!xk.allFinite()) xk = (1.0 - static_cast<double>(k) / s_.intervals) * p_.x_start +
                                  (static_cast<double>(k) / s_.intervals) * goal_;
        guess_.segment<kNx>(kNz * k) = xk;
        guess_.segment<kNu>(kNz * k + kNx) = t <= g.end_time() ? g.input(t) : tail_input;
      }
    } else {
      for (int k = 0; k < n_knots_; ++k) {
        const double s = static_cast<double>(k) / s_.intervals;
        StateVector xk = (1.0 - s) * p_.x_start + s * goal_;
        guess_.segment<kNx>(kNz * k) = xk;
        guess_.segment<kNu>(kNz * k + kNx) = p_.u_ref;
      }
    }
    guess_(h_index_) = h;
    // The slacks the guess needs to meet the elastic rows.
    for (std::size_t e = 0; e < elastic_.size(); ++e) {
      const double v = guess_(elastic_[e].var);
      guess_(slack_index_ + 2 * e) = std::max(0.0, v - elastic_[e].hi);
      guess_(slack_index_ + 2 * e + 1) = std::max(0.0, elastic_[e].lo - v);
    }
  }

  // Broad phase over swept segments (FCL), then the rows.
  void build_collision_rows() {
    if (p_.obstacles == nullptr || s_.separation <= 0.0) return;
    const TrajectoryObstacleMap& map = *p_.obstacles;
    const double h = guess_(h_index_);
    const double horizon = h * s_.intervals;
    // Own swept volume: capsules around the guess's segments, inflated by how far the solution may
    // move and by the separation.
    auto own_manager = std::make_unique<fcl::DynamicAABBTreeCollisionManagerd>();
    std::vector<std::unique_ptr<fcl::CollisionObjectd>> own_objects;
    const double own_radius = s_.broad_phase_slack + 0.5 * s_.separation;
    for (int k = 0; k < s_.intervals; ++k) {
      own_objects.push_back(segment_object(guess_.segment<3>(kNz * k + ix::kPx),
                                           guess_.segment<3>(kNz * (k + 1) + ix::kPx), own_radius));
    }
    for (auto& o : own_objects) own_manager->registerObject(o.get());
    own_manager->setup();
    for (AgentId peer : map.peers()) {
      ++peers_total_;
      // The peer over the same time span, sampled at its own knots and at ours.
      std::vector<Eigen::Vector3d> pts;
      for (int k = 0; k <= s_.intervals; ++k) pts.push_back(map.sample(peer, p_.t0 + h * k)->p_W);
      const double peer_radius =
          0.5 * s_.separation + map.margin(peer) + 0.5 * s_.acceleration_bound * h * h / 8.0;
      // Time-aware: own segment k against the peer's over the same span (interpolated pairing,
      // whose rows compare the same times); the window pairing compares every segment.
      std::vector<bool> knot_near(static_cast<std::size_t>(n_knots_), false);
      bool near = false;
      for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        auto obj = segment_object(pts[i], pts[i + 1], peer_radius);
        bool hit = false;
        if (interpolated()) {
          fcl::CollisionRequestd request;
          fcl::CollisionResultd result;
          hit = fcl::collide(own_objects[i].get(), obj.get(), request, result) > 0;
        } else {
          struct Data { bool hit = false; } data;
          own_manager->collide(obj.get(), &data, [](fcl::CollisionObjectd*, fcl::CollisionObjectd*,
                                                    void* cdata) {
            static_cast<Data*>(cdata)->hit = true;
            return true;  // stop at the first overlap
          });
          hit = data.hit;
        }
        if (hit) knot_near[i] = knot_near[i + 1] = true;
        near = near || hit;
      }
      for (int k = 0; k < n_knots_; ++k) {
        if (forced_.count({k, peer}) != 0) knot_near[static_cast<std::size_t>(k)] = near = true;
      }
      if (!near) continue;
      peers_.push_back(peer);
      peer_speed_[peer] = map.max_speed(peer);
      if (interpolated()) {
        const std::optional<Recovery> rec = recovery_for(peer);
        if (rec) recovery_[peer] = *rec;
        for (int k = 0; k <= s_.intervals; ++k) {
          if (!knot_near[static_cast<std::size_t>(k)]) continue;
          CollisionRow row{k, peer, -1, {}};
          if (rec) {
            if (k == 0) continue;  // the start box decides knot 0
            double d, dd, ddd;
            required_distance(row, h, &d, &dd, &ddd);
            const double t = k * h;
            row.recovery = rec->c0 + rec->c1 * t + rec->c2 * t * t < d;
          }
          add_row(row, h);
        }
      } else {
        const SharedPlan& plan = *map.plan(peer);
        for (int k = 0; k <= s_.intervals; ++k) {
          const double tk = p_.t0 + h * k;
          for (std::size_t l = 0; l < plan.knots.size(); ++l) {
            const double tl = plan.start + plan.knots[l].t;
            if (std::abs(tl - tk) <= s_.pairing_window) add_row({k, peer, static_cast<int>(l), {}}, h);
          }
        }
      }
    }
    (void)horizon;
  }

  // The separation kept from a peer: the planner's, plus the margin of a stale peer.
  double separation_of(AgentId peer) const { return s_.separation + p_.obstacles->margin(peer); }

  // The opening gap asked of a peer already inside the separation at the start, if any.
  std::optional<Recovery> recovery_for(AgentId peer) const {
    const double a = s_.separation_recovery_acceleration;
    if (a <= 0.0) return std::nullopt;
    const PeerSample q = *p_.obstacles->sample(peer, p_.t0);
    const Eigen::Vector3d p = p_.x_start.segment<3>(ix::kPx);
    const double slack = s_.initial_box.head<3>().norm();
    const Eigen::Vector3d delta = p - q.p_W;
    const double gap = delta.norm();
    if (gap + slack >= separation_of(peer)) return std::nullopt;
    const Eigen::Vector3d v_own =
        rotation_matrix(p_.x_start.segment<3>(ix::kRoll)) * p_.x_start.segment<3>(ix::kVx);
    Recovery r;
    r.c0 = gap - slack;
    r.c1 = gap > 1e-6 ? delta.dot(v_own - q.v_W) / gap : 0.0;
    r.c2 = 0.5 * a;
    return r;
  }

  // Adds a row; for the half-space form its normal points from the peer to the guess's knot (if
  // they coincide: straight up when the guess is not below the peer, else straight down).
  void add_row(CollisionRow row, double h_guess) {
    const Eigen::Vector3d p = guess_.segment<3>(kNz * row.knot + ix::kPx);
    const Eigen::Vector3d q = peer_at(row, h_guess).p_W;
    const Eigen::Vector3d delta = p - q;
    if (delta.norm() > 1e-6) {
      row.normal = delta.normalized();
    } else {
      row.normal = Eigen::Vector3d(0.0, 0.0, delta.z() >= 0.0 ? 1.0 : -1.0);
    }
    rows_.push_back(row);
  }

  bool half_space() const {
    if (s_.collision_form == CollisionForm::kAuto) {
      return p_.initial_guess != nullptr && !p_.initial_guess->empty();
    }
    return s_.collision_form == CollisionForm::kHalfSpace;
  }

  // Required distance D and its first two derivatives in h: the opening gap for recovery rows,
  // the inflated separation for other interpolated rows, the plain separation for window rows.
  void required_distance(const CollisionRow& row, double h, double* d, double* dd, double* ddd) const {
    if (row.recovery) {
      const Recovery& r = recovery_.at(row.peer);
      const double k = row.knot;
      *d = r.c0 + r.c1 * k * h + r.c2 * k * k * h * h;
      *dd = r.c1 * k + 2.0 * r.c2 * k * k * h;
      *ddd = 2.0 * r.c2 * k * k;
      return;
    }
    if (!interpolated()) {
      *d = separation_of(row.peer);
      *dd = 0.0;
      *ddd = 0.0;
      return;
    }
    double e, de, dde;
    inflated_separation(row.peer, h, &e, &de, &dde);
    *d = std::sqrt(e);
    *dd = de / (2.0 * *d);
    *ddd = dde / (2.0 * *d) - de * de / (4.0 * e * *d);
  }

  static std::unique_ptr<fcl::CollisionObjectd> segment_object(const Eigen::Vector3d& a,
                                                               const Eigen::Vector3d& b,
                                                               double radius) {
    const Eigen::Vector3d axis = b - a;
    const double length = axis.norm();
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.translation() = 0.5 * (a + b);
    if (length < 1e-9) {
      return std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Sphered>(radius), tf);
    }
    tf.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length)
                      .toRotationMatrix();
    return std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Capsuled>(radius, length), tf);
  }

  // The sphere form's D^2 and its first two derivatives in h: the inflated separation's
  // (interpolated pairing), or a recovery row's D |D| (signed, so that a negative requirement is
  // met by any distance and the row stays smooth).
  void required_squared(const CollisionRow& row, double h, double* d2, double* dd2, double* ddd2) const {
    if (!row.recovery) {
      inflated_separation(row.peer, h, d2, dd2, ddd2);
      return;
    }
    double d, dd, ddd;
    required_distance(row, h, &d, &dd, &ddd);
    const double sign = d >= 0.0 ? 1.0 : -1.0;
    *d2 = d * std::abs(d);
    *dd2 = 2.0 * std::abs(d) * dd;
    *ddd2 = 2.0 * (sign * dd * dd + std::abs(d) * ddd);
  }

  // Squared inflated separation D(h)^2 and its first two derivatives in h (interpolated pairing).
  void inflated_separation(AgentId peer, double h, double* d2, double* dd2, double* ddd2) const {
    const double v = s_.own_speed_bound + peer_speed_.at(peer);
    const double a = s_.acceleration_bound;
    const double base = separation_of(peer) + a * h * h / 8.0;
    *d2 = base * base + 0.25 * v * v * h * h;
    *dd2 = 2.0 * base * (a * h / 4.0) + 0.5 * v * v * h;
    *ddd2 = 2.0 * (a * h / 4.0) * (a * h / 4.0) + 2.0 * base * (a / 4.0) + 0.5 * v * v;
  }

  PeerSample peer_at(const CollisionRow& row, double h) const {
    if (interpolated()) return *p_.obstacles->sample(row.peer, p_.t0 + h * row.knot);
    const PlanKnot& k = p_.obstacles->plan(row.peer)->knots[static_cast<std::size_t>(row.peer_knot)];
    PeerSample s;
    s.p_W = k.p_W;
    return s;
  }

  double collision_value(const CollisionRow& row, const Ipopt::Number* x) const {
    const double h = x[h_index_];
    const Eigen::Map<const Eigen::Vector3d> p(x + kNz * row.knot + ix::kPx);
    const PeerSample q = peer_at(row, h);
    if (half_space()) {
      double d, dd, ddd;
      required_distance(row, h, &d, &dd, &ddd);
      return row.normal.dot(p - q.p_W) - d;
    }
    if (interpolated()) {
      double d2, dd2, ddd2;
      required_squared(row, h, &d2, &dd2, &ddd2);
      return (p - q.p_W).squaredNorm() - d2;
    }
    const double d = separation_of(row.peer);
    return (p - q.p_W).squaredNorm() - d * d;
  }

  void collision_gradient(const CollisionRow& row, const Ipopt::Number* x, Eigen::Vector3d* dp,
                          double* dh) const {
    const double h = x[h_index_];
    const Eigen::Map<const Eigen::Vector3d> p(x + kNz * row.knot + ix::kPx);
    const PeerSample q = peer_at(row, h);
    if (half_space()) {
      double d, dd, ddd;
      required_distance(row, h, &d, &dd, &ddd);
      *dp = row.normal;
      *dh = (interpolated() ? -row.knot * row.normal.dot(q.v_W) : 0.0) - dd;
      return;
    }
    const Eigen::Vector3d delta = p - q.p_W;
    *dp = 2.0 * delta;
    *dh = 0.0;
    if (interpolated()) {
      double d2, dd2, ddd2;
      required_squared(row, h, &d2, &dd2, &ddd2);
      *dh = -2.0 * row.knot * delta.dot(q.v_W) - dd2;
    }
  }

  void collision_hessian(const CollisionRow& row, const Ipopt::Number* x, double mu,
                         Ipopt::Number* values) const {
    const int base = kNz * row.knot + ix::kPx;
    if (half_space()) {
      if (!interpolated()) return;  // linear in p, no h
      const double h = x[h_index_];
      const PeerSample q = peer_at(row, h);
      double d, dd, ddd;
      required_distance(row, h, &d, &dd, &ddd);
      const double k = row.knot;
      values[hess_index(h_index_, h_index_)] += mu * (-k * k * row.normal.dot(q.a_W) - ddd);
      return;
    }
    for (int c = 0; c < 3; ++c) values[hess_index(base + c, base + c)] += 2.0 * mu;
    if (!interpolated()) return;
    const double h = x[h_index_];
    const Eigen::Map<const Eigen::Vector3d> p(x + kNz * row.knot + ix::kPx);
    const PeerSample q = peer_at(row, h);
    const Eigen::Vector3d delta = p - q.p_W;
    const double k = row.knot;
    for (int c = 0; c < 3; ++c) values[hess_index(h_index_, base + c)] += mu * (-2.0 * k * q.v_W(c));
    double d2, dd2, ddd2;
    required_squared(row, h, &d2, &dd2, &ddd2);
    values[hess_index(h_index_, h_index_)] +=
        mu * (2.0 * k * k * q.v_W.squaredNorm() - 2.0 * k * k * delta.dot(q.a_W) - ddd2);
  }

  // Derivative of z_c = (x_c, u_c) over the interval's variables.
  void midpoint_jacobian(int k, double h, Eigen::Matrix<double, kNz, kNv>* mm) const {
    mm->setZero();
    const Eigen::Matrix<double, kNx, kNx> eye = Eigen::Matrix<double, kNx, kNx>::Identity();
    mm->block<kNx, kNx>(0, 0) = 0.5 * eye + (h / 8.0) * knot_a_[k];
    mm->block<kNx, kNu>(0, kNx) = (h / 8.0) * knot_b_[k];
    mm->block<kNx, kNx>(0, kNz) = 0.5 * eye - (h / 8.0) * knot_a_[k + 1];
    mm->block<kNx, kNu>(0, kNz + kNx) = -(h / 8.0) * knot_b_[k + 1];
    mm->block<kNx, 1>(0, kNv - 1) = (knot_f_[k] - knot_f_[k + 1]) / 8.0;
    mm->block<kNu, kNu>(kNx, kNx) = 0.5 * Eigen::Matrix<double, kNu, kNu>::Identity();
    mm->block<kNu, kNu>(kNx, kNz + kNx) = 0.5 * Eigen::Matrix<double, kNu, kNu>::Identity();
  }

  void defect_jacobian(int k, double h, Eigen::Matrix<double, kNx, kNv>* d) const {
    Eigen::Matrix<double, kNz, kNv> mm;
    midpoint_jacobian(k, h, &mm);
    Eigen::Matrix<double, kNx, kNz> jc;
    jc << mid_a_[k], mid_b_[k];
    d->noalias() = (4.0 * h / 6.0) * (jc * mm);
    d->block<kNx, kNx>(0, 0) += Eigen::Matrix<double, kNx, kNx>::Identity() + (h / 6.0) * knot_a_[k];
    d->block<kNx, kNu>(0, kNx) += (h / 6.0) * knot_b_[k];
    d->block<kNx, kNx>(0, kNz) += -Eigen::Matrix<double, kNx, kNx>::Identity() + (h / 6.0) * knot_a_[k + 1];
    d->block<kNx, kNu>(0, kNz + kNx) += (h / 6.0) * knot_b_[k + 1];
    d->col(kNv - 1) += (knot_f_[k] + 4.0 * mid_f_[k] + knot_f_[k + 1]) / 6.0;
  }

  void invalidate() {
    values_ready_ = false;
    jacobians_ready_ = false;
  }

  // The evaluation cache is valid for the x it was computed at.
  void check_point(const Ipopt::Number* x) {
    if (cached_x_.size() == n_ && std::equal(x, x + n_, cached_x_.data())) return;
    cached_x_ = Eigen::Map<const Eigen::VectorXd>(x, n_);
    invalidate();
  }

  bool ensure_values(const Ipopt::Number* x) {
    check_point(x);
    if (values_ready_) return true;
    const double h = x[h_index_];
    for (int k = 0; k < n_knots_; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k);
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx);
      knot_f_[k] = model_.f(xk, uk);
    }
    for (int k = 0; k < s_.intervals; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k), xk1(x + kNz * (k + 1));
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx), uk1(x + kNz * (k + 1) + kNx);
      mid_x_[k] = 0.5 * (xk + xk1) + (h / 8.0) * (knot_f_[k] - knot_f_[k + 1]);
      mid_u_[k] = 0.5 * (uk + uk1);
      mid_f_[k] = model_.f(mid_x_[k], mid_u_[k]);
    }
    for (const StateVector& f : knot_f_) if (!f.allFinite()) return false;
    for (const StateVector& f : mid_f_) if (!f.allFinite()) return false;
    values_ready_ = true;
    return true;
  }

  bool ensure_jacobians(const Ipopt::Number* x) {
    check_point(x);
    if (jacobians_ready_) return true;
    if (!ensure_values(x)) return false;
    for (int k = 0; k < n_knots_; ++k) {
      const Eigen::Map<const StateVector> xk(x + kNz * k);
      const Eigen::Map<const InputVector> uk(x + kNz * k + kNx);
      StateVector f;
      model_.linearize(xk, uk, &f, &knot_a_[k], &knot_b_[k]);
    }
    for (int k = 0; k < s_.intervals; ++k) {
      StateVector f;
      model_.linearize(mid_x_[k], mid_u_[k], &f, &mid_a_[k], &mid_b_[k]);
    }
    jacobians_ready_ = true;
    return true;
  }

  // Structural patterns of one interval's defect Jacobian (16 x 41) and Lagrangian Hessian
  // (41 x 41), propagated from the model's patterns through the chain rule of x_c.
  void build_interval_patterns() {
    using IntM = Eigen::Matrix<int, kNz, kNv>;
    IntM mp = IntM::Zero();  // dz_c / d(z_k, z_{k+1}, h)
    for (int i = 0; i < kNx; ++i) {
      mp(i, i) = 1;
      mp(i, kNz + i) = 1;
      mp(i, kNv - 1) = 1;
    }
    mp.block<kNx, kNz>(0, 0) = mp.block<kNx, kNz>(0, 0).cwiseMax(pattern_.jac);
    mp.block<kNx, kNz>(0, kNz) = mp.block<kNx, kNz>(0, kNz).cwiseMax(pattern_.jac);
    for (int i = 0; i < kNu; ++i) {
      mp(kNx + i, kNx + i) = 1;
      mp(kNx + i, kNz + kNx + i) = 1;
    }
    // The defect x_k - x_{k+1} + h/6 (f_k + 4 f_c + f_{k+1}) has the pattern of x_c's rows of
    // mp (identities, f_k, f_{k+1}, h) plus that of f_c through the chain rule.
    const Eigen::Matrix<int, kNx, kNv> jp =
        (pattern_.jac * mp).cwiseMin(1).cwiseMax(mp.topRows<kNx>());
    jac_entries_.clear();
    for (int i = 0; i < kNx; ++i) {
      for (int c = 0; c < kNv; ++c) {
        if (jp(i, c) != 0) jac_entries_.emplace_back(i, c);
      }
    }
    Eigen::Matrix<int, kNv, kNv> hp = (mp.transpose() * pattern_.hess * mp).cwiseMin(1);
    hp.block<kNz, kNz>(0, 0) = hp.block<kNz, kNz>(0, 0).cwiseMax(pattern_.hess);
    hp.block<kNz, kNz>(kNz, kNz) = hp.block<kNz, kNz>(kNz, kNz).cwiseMax(pattern_.hess);
    hp.diagonal().setOnes();   // cost and trajectory-obstacle rows
    hp.row(kNv - 1).setOnes(); // h couples with everything
    hp.col(kNv - 1).setOnes();
    hess_pattern_ = hp;
  }

  // Hessian structure: the structural lower triangle of every interval's (z_k, z_{k+1}, h) block,
  // its entries numbered in (row, column) order.
  static std::size_t lower(int r, int c) {
    return static_cast<std::size_t>(r) * (static_cast<std::size_t>(r) + 1) / 2 + static_cast<std::size_t>(c);
  }
  void build_hessian_structure() {
    hess_lookup_.assign(lower(n_, 0), -1);
    for (int k = 0; k < s_.intervals; ++k) {
      for (int a = 0; a < kNv; ++a) {
        for (int b = 0; b <= a; ++b) {
          if (hess_pattern_(a, b) == 0) continue;
          int r = interval_var(k, a), c = interval_var(k, b);
          if (r < c) std::swap(r, c);
          hess_lookup_[lower(r, c)] = 0;
        }
      }
    }
    int e = 0;
    for (int r = 0; r < n_; ++r) {
      for (int c = 0; c <= r; ++c) {
        int& entry = hess_lookup_[lower(r, c)];
        if (entry < 0) continue;
        entry = e++;
        hess_rows_.push_back(r);
        hess_cols_.push_back(c);
      }
    }
    // Flat lookup tables for the hot path: lower-triangle index of every interval's (a, b) pair.
    interval_index_.assign(static_cast<std::size_t>(s_.intervals) * kNv * kNv, -1);
    for (int k = 0; k < s_.intervals; ++k) {
      for (int a = 0; a < kNv; ++a) {
        for (int b = 0; b <= a; ++b) {
          int r = interval_var(k, a), c = interval_var(k, b);
          if (r < c) std::swap(r, c);
          interval_index_[(static_cast<std::size_t>(k) * kNv + a) * kNv + b] = hess_lookup_[lower(r, c)];
        }
      }
    }
  }

  int hess_index(int r, int c) const {
    if (r < c) std::swap(r, c);
    const int e = hess_lookup_.at(lower(r, c));
    if (e < 0) throw std::out_of_range("no Hessian entry at (" + std::to_string(r) + ", " + std::to_string(c) + ")");
    return e;
  }

  int interval_entry(int k, int a, int b) const {
    return interval_index_[(static_cast<std::size_t>(k) * kNv + a) * kNv + b];
  }

  void scatter_interval(int k, const IntervalMatrix& hi, Ipopt::Number* values) const {
    for (int a = 0; a < kNv; ++a) {
      for (int b = 0; b <= a; ++b) {
        const int e = interval_entry(k, a, b);
        if (e >= 0) values[e] += hi(a, b);
      }
    }
  }

  // Knot k's own 20 x 20 block: it is the leading block of interval k (the trailing one of N-1).
  void scatter_knot(int k, const ZMatrix& hk, Ipopt::Number* values) const {
    const int interval = std::min(k, s_.intervals - 1);
    const int offset = k == s_.intervals ? kNz : 0;
    for (int a = 0; a < kNz; ++a) {
      for (int b = 0; b <= a; ++b) {
        const int e = interval_entry(interval, offset + a, offset + b);
        if (e >= 0) values[e] += hk(a, b);
      }
    }
  }

  const FlightModel& model_;
  const ModelPattern& pattern_;
  const PlannerSettings& s_;
  const PlanningProblem& p_;
  const WarmStart* warm_;
  Clock clock_;
  double start_time_ = 0.0;
  int n_knots_ = 0, n_ = 0, h_index_ = 0;
  std::vector<ElasticRow> elastic_;
  int slack_index_ = 0;  // the first elastic row's first slack; two per row
  Eigen::VectorXd hard_lo_, hard_hi_;  // bounds of the knots' variables
  double bound_excess_ = 0.0;
  StateVector goal_;
  Eigen::VectorXd guess_;
  std::vector<CollisionRow> rows_;
  std::vector<AgentId> peers_;
  int peers_total_ = 0;
  std::set<std::pair<int, AgentId>> forced_;  // (knot, peer) rows kept whatever the broad phase says
  std::map<AgentId, double> peer_speed_;
  std::map<AgentId, Recovery> recovery_;
  std::vector<int> hess_rows_, hess_cols_;
  std::vector<int> hess_lookup_;  ///< lower triangle by lower(r, c): entry number, -1 if none
  std::vector<int> interval_index_;
  std::vector<std::pair<int, int>> jac_entries_;  // (defect row, interval column) of one interval
  Eigen::Matrix<int, kNv, kNv> hess_pattern_;
  std::vector<int> hess_active_;  // z indices of the model Hessian's structurally nonzero rows

  bool values_ready_ = false, jacobians_ready_ = false;
  Eigen::VectorXd cached_x_;
  std::vector<StateVector> knot_f_, mid_x_, mid_f_;
  std::vector<InputVector> mid_u_;
  std::vector<StateMatrix> knot_a_, mid_a_;
  std::vector<InputMatrix> knot_b_, mid_b_;

  Eigen::VectorXd solution_, zl_, zu_, lambda_;
  double final_cost_ = 0.0;
  double final_box_excess_ = 0.0;
  bool stopped_by_budget_ = false;
  bool stalled_ = false, stall_checked_ = false, cancelled_ = false, deadline_hit_ = false;
  double initial_infeasibility_ = 0.0;

 public:
  int peers_total() const { return peers_total_; }

  /// The hard safety check of the time-aware broad phase: the (knot, peer) pairs without a row
  /// whose knot, at solution z, is closer to the peer's plan than the row would require (the
  /// inflated separation at z's h). Interpolated pairing only (the window pairing's broad phase
  /// is not time-aware).
  std::set<std::pair<int, AgentId>> unrowed_violations(const Eigen::VectorXd& z) {
    std::set<std::pair<int, AgentId>> out;
    if (!interpolated() || p_.obstacles == nullptr || s_.separation <= 0.0) return out;
    std::set<std::pair<int, AgentId>> rowed;
    for (const CollisionRow& r : rows_) rowed.insert({r.knot, r.peer});
    const double h = z(h_index_);
    for (AgentId peer : p_.obstacles->peers()) {
      if (peer_speed_.count(peer) == 0) peer_speed_[peer] = p_.obstacles->max_speed(peer);
      double d2, dd2, ddd2;
      inflated_separation(peer, h, &d2, &dd2, &ddd2);
      for (int k = 1; k < n_knots_; ++k) {
        if (rowed.count({k, peer}) != 0) continue;
        const Eigen::Vector3d p = z.segment<3>(kNz * k + ix::kPx);
        const Eigen::Vector3d q = p_.obstacles->sample(peer, p_.t0 + h * k)->p_W;
        if ((p - q).squaredNorm() < d2 - 1e-9) out.insert({k, peer});
      }
    }
    return out;
  }
};

// ---------------------------------------------------------------------------------------------
// The optimizer.

struct TrajectoryOptimizer::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  ModelPattern pattern;
};

TrajectoryOptimizer::TrajectoryOptimizer(const FlightModel& model, PlannerSettings settings,
                                         Clock clock)
    : model_(model), settings_(std::move(settings)), clock_(std::move(clock)),
      impl_(std::make_unique<Impl>()) {
  settings_.validate();
  impl_->pattern = model_pattern(model_);
  impl_->app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *impl_->app->Options();
  o.SetIntegerValue("print_level", 0);
  o.SetStringValue("sb", "yes");  // no banner
  o.SetStringValue("hessian_approximation", "exact");
  o.SetStringValue("mu_strategy", "adaptive");
  o.SetNumericValue("tol", settings_.tolerance);
  o.SetNumericValue("constr_viol_tol", settings_.constraint_tolerance);
  o.SetNumericValue("acceptable_tol", settings_.acceptable_tolerance);
  o.SetNumericValue("acceptable_constr_viol_tol", 1e-7);
  o.SetIntegerValue("acceptable_iter", 3);
  o.SetNumericValue("acceptable_obj_change_tol", settings_.acceptable_objective_change);
  o.SetIntegerValue("max_iter", settings_.max_iterations);
  o.SetNumericValue("max_cpu_time", settings_.cpu_time_budget);
  // Linear algebra (docs/performance.md). Ours: registered as Ipopt's MA27, whose pivot
  // tolerance is our threshold u, with Ipopt's MA27 defaults (1e-8, raised towards 1e-4 when a
  // solution is not accurate enough; u = 0.01 took 17.5 s against 14.3 s for 20 s of a 3-plane
  // box, in the same iterations, with an earlier version). MUMPS: its matching and scaling of
  // the KKT matrix cost about 6 % of the instructions and changed no iteration count at this size
  // (callgrind on 50 warm replans). Ipopt's default of one iterative-refinement solve per step
  // even when the first solve's residual is already small cost another 7 % (it still refines
  // when the residual is large).
  if (settings_.linear_solver == LinearSolver::kStructured) {
    kkt_ldl::register_with_ipopt();
    o.SetStringValue("linear_solver", "ma27");
    o.SetStringValue("linear_system_scaling", "none");
    o.SetNumericValue("ma27_pivtol", 1e-8);
    o.SetNumericValue("ma27_pivtolmax", 1e-4);
  } else {
    o.SetStringValue("linear_solver", "mumps");
    o.SetIntegerValue("mumps_permuting_scaling", 0);
    o.SetIntegerValue("mumps_scaling", 0);
  }
  o.SetIntegerValue("min_refinement_steps", 0);
  // Mehrotra's affine-scaling corrector in the adaptive barrier update's free mode: one more
  // back-solve per iteration, no more factorizations, and fewer iterations (50 replans with 3
  // peers: 647 -> 525 warm, 742 -> 712 cold; without peers 358 -> 311 warm, 572 -> 516 cold).
  o.SetStringValue("corrector_type", "affine");
  for (const auto& [name, value] : settings_.ipopt_options) {
    // Numeric if it parses as one, else integer, else string.
    char* end = nullptr;
    const double d = std::strtod(value.c_str(), &end);
    const bool numeric = end != value.c_str() && *end == '\0';
    if (numeric && value.find_first_of(".eE") == std::string::npos) {
      o.SetIntegerValue(name, static_cast<int>(d));
    } else if (numeric) {
      o.SetNumericValue(name, d);
    } else {
      o.SetStringValue(name, value);
    }
  }
  if (impl_->app->Initialize() != Ipopt::Solve_Succeeded) {
    throw std::runtime_error("Ipopt failed to initialise (check the Ipopt options)");
  }
}

TrajectoryOptimizer::~TrajectoryOptimizer() = default;

PlanResult TrajectoryOptimizer::solve(const PlanningProblem& problem) {
  PlanResult result;
  const double t_start = clock_ ? clock_() : 0.0;
  if (!problem.x_start.allFinite() || !problem.x_goal.allFinite() || !problem.x_ref.allFinite() ||
      !problem.u_ref.allFinite() || !std::isfinite(problem.t0)) {
    result.status = SolveStatus::kFailed;
    result.message = "the problem has a non-finite number";
    return result;
  }
  // Quick infeasibility checks: the goal box must intersect the state bounds, and the goal must be
  // reachable at the fastest speed within the longest horizon.
  StateVector goal = problem.x_goal;
  goal(ix::kYaw) = unwrap_angle(goal(ix::kYaw), problem.x_start(ix::kYaw));
  const int elastic = settings_.final_box_penalty > 0.0 ? kElastic : 0;
  for (int i = elastic; i < kNx; ++i) {
    if (goal(i) - settings_.final_box(i) > settings_.x_max(i) ||
        goal(i) + settings_.final_box(i) < settings_.x_min(i)) {
      result.status = SolveStatus::kInfeasible;
      result.message = "the goal box lies outside the state bounds (state " + std::to_string(i) + ")";
      return result;
    }
  }
  const double max_speed = settings_.x_max.segment<3>(ix::kVx).cwiseAbs()
                               .cwiseMax(settings_.x_min.segment<3>(ix::kVx).cwiseAbs()).norm();
  const double reach = max_speed * settings_.h_max * settings_.intervals;
  const double distance = (goal.segment<3>(ix::kPx) - problem.x_start.segment<3>(ix::kPx)).norm() -
                          settings_.final_box.head<3>().norm() - settings_.initial_box.head<3>().norm();
  if (elastic == 0 && distance > reach) {
    result.status = SolveStatus::kInfeasible;
    result.message = "the goal is out of reach: " + std::to_string(distance) + " m away, at most " +
                     std::to_string(reach) + " m in the longest horizon";
    return result;
  }

  // A peer already within the separation of the start box cannot be avoided by any plan; unless
  // recovery rows ask for the gap to open instead.
  const bool recovers = settings_.separation_recovery_acceleration > 0.0 &&
                        settings_.pairing == CollisionPairing::kInterpolated;
  if (problem.obstacles != nullptr && settings_.separation > 0.0 && !recovers) {
    const double slack = settings_.initial_box.head<3>().norm();
    for (AgentId peer : problem.obstacles->peers()) {
      const double gap =
          (problem.obstacles->sample(peer, problem.t0)->p_W - problem.x_start.segment<3>(ix::kPx)).norm();
      if (gap + slack < settings_.separation + problem.obstacles->margin(peer)) {
        result.status = SolveStatus::kInfeasible;
        result.message = "separation impossible: peer " + std::to_string(peer) + " is " +
                         std::to_string(gap) + " m from the start, closer than " +
                         std::to_string(settings_.separation) + " m";
        return result;
      }
    }
  }

  if (problem.max_iterations < 0) {
    result.status = SolveStatus::kFailed;
    result.message = "max_iterations must be >= 0 (0: the settings' limit)";
    return result;
  }
  if (problem.stall_iterations < 0 || !(problem.stall_fraction > 0.0 && problem.stall_fraction <= 1.0)) {
    result.status = SolveStatus::kFailed;
    result.message = "stall_iterations must be >= 0 and stall_fraction in (0, 1]";
    return result;
  }
  Ipopt::OptionsList& o = *impl_->app->Options();
  o.SetIntegerValue("max_iter",
                    problem.max_iterations > 0 ? problem.max_iterations : settings_.max_iterations);
  const bool warm = problem.warm_start != nullptr && problem.warm_start->valid &&
                    problem.warm_start->intervals == settings_.intervals;
  if (warm) {
    // The previous plan and multipliers, with the adaptive barrier update and the probing
    // (Mehrotra) oracle, variables pushed 1e-2 inside their bounds. With peers the shifted plan
    // violates the moved goal box and some half-space rows, and the monotone update from
    // mu_init = 1e-6 with 1e-6 pushes crawled through tens of steps cut short by the
    // fraction-to-boundary rule. 50 warm replans (docs/performance.md), 3 peers: 925 iterations
    // monotone, 647 adaptive, 522 with the affine corrector; no peers: 314, 358, 309. Here
    // mu_init only sets the first iteration's barrier.
    o.SetStringValue("mu_strategy", "adaptive");
    o.SetStringValue("mu_oracle", "probing");
    o.SetStringValue("warm_start_init_point", "yes");
    o.SetNumericValue("mu_init", settings_.warm_start_mu_init);
    o.SetNumericValue("warm_start_bound_push", 1e-2);
    o.SetNumericValue("warm_start_bound_frac", 1e-2);
    o.SetNumericValue("warm_start_slack_bound_push", 1e-2);
    o.SetNumericValue("warm_start_slack_bound_frac", 1e-2);
    o.SetNumericValue("warm_start_mult_bound_push", 1e-6);
  } else {
    o.SetStringValue("mu_strategy", "adaptive");
    // Probing cold: 735 iterations against 572 (50 cold solves, before the corrector).
    o.SetStringValue("mu_oracle", "quality-function");
    o.SetStringValue("warm_start_init_point", "no");
    o.SetNumericValue("mu_init", 0.1);
  }

  // Solved once with the rows the time-aware broad phase keeps; if the solution comes closer to
  // a peer at a knot without a row than that row would allow (the solution moved further from
  // its guess than the broad phase's slack, or h moved the knots' times), solved again with those
  // rows kept, at most twice more.
  Ipopt::SmartPtr<TrajectoryNlp> nlp;
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  std::set<std::pair<int, AgentId>> forced;
  for (int pass = 0; pass < 3; ++pass) {
    nlp = new TrajectoryNlp(model_, impl_->pattern, settings_, problem,
                            warm ? problem.warm_start : nullptr, clock_, t_start, forced);
    try {
      status = impl_->app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
    } catch (const std::exception& e) {
      result.status = SolveStatus::kFailed;
      result.message = std::string("Ipopt threw: ") + e.what();
      return result;
    }
    if (Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = impl_->app->Statistics(); IsValid(stats)) {
      result.iterations += stats->IterationCount();
      result.solve_time += stats->TotalCPUTime();
    }
    const bool converged = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
    if (!converged || nlp->solution().size() == 0) break;
    const std::set<std::pair<int, AgentId>> missed = nlp->unrowed_violations(nlp->solution());
    if (missed.empty()) break;
    ++result.broad_phase_misses;
    forced.insert(missed.begin(), missed.end());
  }
  result.collision_constraints = nlp->collision_rows();
  result.peers_considered = nlp->peers_considered();
  result.peers_total = nlp->peers_total();
  result.recovering_peers = nlp->recovering_peers();
  if (clock_) result.solve_time = clock_() - t_start;

  switch (status) {
    case Ipopt::Solve_Succeeded: result.status = SolveStatus::kSolved; break;
    case Ipopt::Solved_To_Acceptable_Level: result.status = SolveStatus::kAcceptable; break;
    case Ipopt::Infeasible_Problem_Detected:
    case Ipopt::Restoration_Failed: result.status = SolveStatus::kInfeasible; break;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded: result.status = SolveStatus::kBudgetExceeded; break;
    case Ipopt::User_Requested_Stop:
      result.status = nlp->stopped_by_budget() ? SolveStatus::kBudgetExceeded : SolveStatus::kFailed;
      break;
    default: result.status = SolveStatus::kFailed; break;
  }
  result.message = "Ipopt status " + std::to_string(static_cast<int>(status));
  if (nlp->cancelled()) result.message += "; cancelled";
  result.stopped_at_deadline = nlp->deadline_hit();
  if (nlp->deadline_hit()) result.message += "; stopped at the deadline";
  if (nlp->stalled()) {
    result.message += "; stalled: still infeasible after " + std::to_string(problem.stall_iterations) +
                      " iterations";
  }

  HermiteTrajectory plan;
  double max_defect = 0.0, margin = std::numeric_limits<double>::infinity();
  const bool have_point = nlp->solution().size() > 0;
  const bool finite = have_point && nlp->make_plan(nlp->solution(), &plan, &max_defect, &margin);
  result.max_defect = max_defect;
  result.min_clearance_margin = margin;
  result.cost = nlp->final_cost();
  result.final_box_excess = std::max(0.0, nlp->final_box_excess());
  result.bound_excess = std::max(0.0, nlp->bound_excess());
  if (result.usable()) {
    if (!finite || max_defect > 1e-4 || margin < -1e-4) {
      result.status = SolveStatus::kFailed;
      result.message += finite ? "; the returned point violates its constraints" : "; non-finite solution";
    } else {
      result.plan = std::move(plan);
      WarmStart& w = result.warm_start;
      w.z_lower = nlp->z_lower();
      w.z_upper = nlp->z_upper();
      w.lambda_defects = nlp->lambda().head(kNx * settings_.intervals);
      w.lambda_collision = nlp->collision_multipliers();
      w.intervals = settings_.intervals;
      w.h = result.plan.time_step();
      w.valid = true;
    }
  }
  return result;
}

}  // namespace wingswarm::core

// Ipopt 3.11 times every function evaluation and linear solve, each start and stop reading the
// process's CPU time and its system time with getrusage (3.12 added an option to stop this):
// 427 024 system calls in 10 s of a 3-plane box (strace), each 1.3-1.6 us in the kernel on
// these virtual machines, 10 % of a swarm simulation's time (docs/performance.md). Ipopt calls
// both functions through its procedure linkage table, so these definitions, in the program, are
// the ones it gets (a unit test checks).
// - The system time feeds only the timing statistics Ipopt can print, which we never ask for:
//   here it is 0.
// - The CPU time is what max_cpu_time (PlannerSettings::cpu_time_budget) is checked against, once
//   per iteration, and what the timing statistics add up. Here it is the calling thread's CPU time
//   (CLOCK_THREAD_CPUTIME_ID: the solve's own, user and system, to the nanosecond; Ipopt's is
//   getrusage's user time of every thread of the process, which the kernel apportions from
//   scheduler ticks and so advances in steps of up to tens of milliseconds), read from the kernel
//   only when at least a millisecond of the monotonic clock (a vDSO read, no system call) has
//   passed since this thread last read it, and the last reading otherwise.
//   It never runs ahead of the thread's CPU time and lags it by at most a millisecond, so a
//   budget is kept to within a millisecond; tasks shorter than that add up to less than they
//   took in the statistics, which only the total of a solve is read from.
namespace Ipopt {
Number SysTime() { return 0.0; }

Number CpuTime() {
  thread_local double last_read = -1.0;  // monotonic clock at the last kernel reading [s]
  thread_local double cpu = 0.0;         // that reading [s]
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  const double t = static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  if (last_read < 0.0 || t - last_read >= 1e-3) {
    timespec used{};
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &used) == 0) {
      cpu = std::max(cpu, static_cast<double>(used.tv_sec) +
                              1e-9 * static_cast<double>(used.tv_nsec));
    }
    last_read = t;
  }
  return cpu;
}
}  // namespace Ipopt
