#include "wingswarm/core/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "wingswarm/core/frames.hpp"

namespace wingswarm::core {
namespace {

constexpr double kPi = std::numbers::pi;

double wrap(double a) { return std::remainder(a, 2.0 * kPi); }

}  // namespace

StateVector goal_state(const GoalShape& shape, const Eigen::Vector3d& p_W, double yaw,
                       double curvature) {
  StateVector x = shape.trim;
  x.segment<3>(ix::kPx) = p_W;
  const double yaw_rate = shape.speed * curvature;  // [rad/s], > 0 left
  // Coordinated turn: tan(bank) = V psi' / g; a left turn lowers the left wing, roll < 0.
  x(ix::kRoll) = -std::atan(shape.speed * yaw_rate / shape.gravity);
  x(ix::kYaw) = yaw;
  const Eigen::Matrix3d r_WB = rotation_matrix(x.segment<3>(ix::kRoll));
  x.segment<3>(ix::kWx) = r_WB.transpose() * Eigen::Vector3d(0.0, 0.0, yaw_rate);
  return x;
}

// ---------------------------------------------------------------------------------------------
// Box

void BoxPatternSettings::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("box pattern: " + what); };
  if (!(length_x > 0.0) || !(length_y > 0.0)) fail("length_x and length_y must be > 0");
  if (!(corner_radius >= 0.0) || corner_radius > 0.5 * std::min(length_x, length_y)) {
    fail("corner_radius must be in [0, min(length_x, length_y) / 2]");
  }
  if (!std::isfinite(altitude) || !center.allFinite()) fail("center and altitude must be finite");
}

BoxPattern::BoxPattern(BoxPatternSettings settings, GoalShape shape)
    : settings_(settings), shape_(shape) {
  settings_.validate();
  const double rc = settings_.corner_radius;
  const double lx = settings_.length_x, ly = settings_.length_y;
  // Counter-clockwise from the middle of the bottom edge, heading +x; mirrored in y for CW.
  const double straight[4] = {lx - 2 * rc, ly - 2 * rc, lx - 2 * rc, ly - 2 * rc};
  Eigen::Vector2d p(0.0, -0.5 * ly);
  double yaw = 0.0;
  auto add = [&](double length, double curvature) {
    if (length <= 1e-12) return;
    pieces_.push_back({p, yaw, length, curvature});
    if (curvature == 0.0) {
      p += length * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    } else {
      const double turn = length * curvature;
      const double r = 1.0 / curvature;
      p += r * Eigen::Vector2d(std::sin(yaw + turn) - std::sin(yaw),
                               -std::cos(yaw + turn) + std::cos(yaw));
      yaw += turn;
    }
  };
  add(0.5 * straight[0], 0.0);
  for (int side = 1; side <= 4; ++side) {
    if (rc > 0.0) add(0.5 * kPi * rc, 1.0 / rc);
    else yaw += 0.5 * kPi;  // sharp corner
    add(side < 4 ? straight[side % 4] : 0.5 * straight[0], 0.0);
  }
  if (settings_.clockwise) {
    for (Piece& piece : pieces_) {
      piece.start.y() = -piece.start.y();
      piece.yaw = -piece.yaw;
      piece.curvature = -piece.curvature;
    }
  }
  for (Piece& piece : pieces_) piece.start += settings_.center;
  for (const Piece& piece : pieces_) perimeter_ += piece.length;
}

void BoxPattern::at(double s, Eigen::Vector3d* p_W, double* yaw, double* curvature) const {
  s = std::fmod(s, perimeter_);
  if (s < 0.0) s += perimeter_;
  for (const Piece& piece : pieces_) {
    if (s <= piece.length || &piece == &pieces_.back()) {
      s = std::min(s, piece.length);
      Eigen::Vector2d q;
      double heading = piece.yaw;
      if (piece.curvature == 0.0) {
        q = piece.start + s * Eigen::Vector2d(std::cos(piece.yaw), std::sin(piece.yaw));
      } else {
        const double r = 1.0 / piece.curvature;
        heading = piece.yaw + s * piece.curvature;
        q = piece.start + r * Eigen::Vector2d(std::sin(heading) - std::sin(piece.yaw),
                                              -std::cos(heading) + std::cos(piece.yaw));
      }
      *p_W = Eigen::Vector3d(q.x(), q.y(), settings_.altitude);
      *yaw = wrap(heading);
      *curvature = piece.curvature;
      return;
    }
    s -= piece.length;
  }
}

double BoxPattern::project(const Eigen::Vector3d& p_W, double from, double window) const {
  const double ds = 0.01;  // [m]
  double lo = from - 1.0, hi = from + window;
  if (from < 0.0) {
    lo = 0.0;
    hi = perimeter_;
  }
  double best_s = lo, best = 1e300;
  Eigen::Vector3d q;
  double yaw = 0.0, kappa = 0.0;
  for (double s = lo; s <= hi; s += ds) {
    at(s, &q, &yaw, &kappa);
    const double d = (q.head<2>() - p_W.head<2>()).squaredNorm();
    if (d < best) {
      best = d;
      best_s = s;
    }
  }
  return best_s;
}

StateVector BoxPattern::goal(double /*t0*/, const StateVector& x_start) {
  const Eigen::Vector3d p = x_start.segment<3>(ix::kPx);
  // Progress only moves forward along the path, within a window a plane can cover in a horizon
  // (a plane displaced sideways near a corner must not jump to the other leg).
  progress_ = progress_ < 0.0 ? project(p, -1.0, 0.0)
                              : std::max(progress_, project(p, progress_, 2.0));
  Eigen::Vector3d q;
  double yaw = 0.0, kappa = 0.0;
  at(progress_ + shape_.speed * shape_.lookahead, &q, &yaw, &kappa);
  return goal_state(shape_, q, yaw, kappa);
}

double BoxPattern::edge_middle(int edge) const {
  const double rc = settings_.corner_radius;
  const double lx = settings_.length_x, ly = settings_.length_y;
  const double corner = 0.5 * kPi * rc;
  const double mids[4] = {0.0, 0.5 * lx - rc + corner + 0.5 * (ly - 2 * rc), 0.5 * perimeter_,
                          perimeter_ - (0.5 * lx - rc + corner + 0.5 * (ly - 2 * rc))};
  return mids[((edge % 4) + 4) % 4];
}

std::unique_ptr<ReferencePattern> BoxPattern::clone() const {
  return std::make_unique<BoxPattern>(*this);
}

void BoxPattern::launch_pose(double fraction, Eigen::Vector3d* p_W, double* yaw) const {
  double kappa = 0.0;
  at(fraction * perimeter_, p_W, yaw, &kappa);
}

// ---------------------------------------------------------------------------------------------
// Search

void SearchPatternSettings::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("search pattern: " + what);
  };
  if (!(size > 0.0) || !(spacing > 0.0) || spacing > size) fail("need 0 < spacing <= size");
  if (!(capture_radius > 0.0) || !(pass_radius >= capture_radius)) {
    fail("need 0 < capture_radius <= pass_radius");
  }
  if (!(min_leg >= 0.0) || min_leg > size) fail("min_leg must be in [0, size]");
  if (!(max_heading_change > 0.0) || max_heading_change > kPi) {
    fail("max_heading_change must be in (0, pi]");
  }
  if (!(containment_margin >= 0.0)) fail("containment_margin must be >= 0");
  if (!(max_escape_heading_change >= max_heading_change) || max_escape_heading_change > kPi) {
    fail("max_escape_heading_change must be in [max_heading_change, pi]");
  }
  if (!std::isfinite(altitude) || !center.allFinite()) fail("center and altitude must be finite");
}

SearchPattern::SearchPattern(SearchPatternSettings settings, GoalShape shape)
    : settings_(settings), shape_(shape), rng_(settings.seed) {
  settings_.validate();
  target_ = draw_point(settings_.center);
}

Eigen::Vector2d SearchPattern::draw_point(const Eigen::Vector2d& away_from) {
  const int n = static_cast<int>(std::floor(settings_.size / settings_.spacing + 1e-9)) + 1;
  const double half = 0.5 * settings_.spacing * (n - 1);
  std::uniform_int_distribution<int> pick(0, n - 1);
  Eigen::Vector2d q = away_from;
  // Rejection sampling; with min_leg <= size a far enough point exists (a corner is).
  for (int attempt = 0; attempt < 1000; ++attempt) {
    q = settings_.center + Eigen::Vector2d(-half + settings_.spacing * pick(rng_),
                                           -half + settings_.spacing * pick(rng_));
    if ((q - away_from).norm() >= settings_.min_leg) break;
  }
  return q;
}

StateVector SearchPattern::goal(double /*t0*/, const StateVector& x_start) {
  const Eigen::Vector2d p = x_start.segment<2>(ix::kPx);
  const double yaw = x_start(ix::kYaw);
  const Eigen::Vector2d heading(std::cos(yaw), std::sin(yaw));
  Eigen::Vector2d to = target_ - p;
  const bool passed = to.dot(heading) < 0.0 && to.norm() < settings_.pass_radius;
  if (to.norm() < settings_.capture_radius || passed) {
    target_ = draw_point(target_);
    ++reached_;
    to = target_ - p;
  }
  // A constant-curvature arc of length L = V * lookahead turning toward the target.
  const double length = shape_.speed * shape_.lookahead;
  auto arc_end = [&](double turn) {
    const double chord =
        std::abs(turn) < 1e-9 ? length : 2.0 * length / turn * std::sin(0.5 * turn);
    return Eigen::Vector2d(p + chord * Eigen::Vector2d(std::cos(yaw + 0.5 * turn),
                                                       std::sin(yaw + 0.5 * turn)));
  };
  const double half = 0.5 * settings_.size + settings_.containment_margin;
  auto outside = [&](const Eigen::Vector2d& q) {
    const Eigen::Vector2d d = (q - settings_.center).cwiseAbs();
    return std::max(d.x() - half, d.y() - half);  // > 0: outside [m]
  };
  const double desired = wrap(std::atan2(to.y(), to.x()) - yaw);
  double turn = std::clamp(desired, -settings_.max_heading_change, settings_.max_heading_change);
  if (outside(arc_end(turn)) > 0.0) {
    // Turn harder until the arc ends inside: toward the target's side first, then the other.
    double best_turn = turn, best = outside(arc_end(turn));
    const double side = desired >= 0.0 ? 1.0 : -1.0;
    for (const double sign : {side, -side}) {
      for (double m = 0.1; m <= settings_.max_escape_heading_change + 1e-9; m += 0.1) {
        const double candidate = sign * m;
        const double o = outside(arc_end(candidate));
        if (o < best) {
          best = o;
          best_turn = candidate;
        }
        if (o <= 0.0) break;
      }
      if (best <= 0.0) break;
    }
    turn = best_turn;
  }
  const Eigen::Vector2d q = arc_end(turn);
  return goal_state(shape_, Eigen::Vector3d(q.x(), q.y(), settings_.altitude), wrap(yaw + turn),
                    turn / length);
}

std::unique_ptr<ReferencePattern> SearchPattern::clone() const {
  return std::make_unique<SearchPattern>(*this);
}

void SearchPattern::launch_pose(double fraction, Eigen::Vector3d* p_W, double* yaw) const {
  // Launch on a circle around the grid's centre, heading inward-tangent, spread by fraction.
  const double angle = 2.0 * kPi * fraction;
  const double r = 0.5 * settings_.size;
  *p_W = Eigen::Vector3d(settings_.center.x() + r * std::cos(angle),
                         settings_.center.y() + r * std::sin(angle), settings_.altitude);
  *yaw = wrap(angle + 0.5 * kPi + 0.3);
}

}  // namespace wingswarm::core
