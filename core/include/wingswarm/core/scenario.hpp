#pragma once
// Goals from references: the paper's box and search patterns (section "Experiments"). A pattern
// turns the predicted start state x_hat_0 of a solve into the goal state x_f about one horizon
// ahead. Positions in world frame W [m], z up; headings are yaw about z_W [rad], CCW positive.

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "wingswarm/core/state.hpp"

namespace wingswarm::core {

/// What a goal is built from: a trimmed level-flight state at the cruise speed (its deflections,
/// thrust and body velocity), the cruise speed and the look-ahead time.
struct GoalShape {
  StateVector trim = StateVector::Zero();  ///< level flight at `speed`, yaw 0
  double speed = 4.0;                      ///< cruise speed [m/s]
  double lookahead = 1.0;                  ///< goal this far ahead in time (about one horizon) [s]
  double gravity = 9.81;                   ///< [m/s^2]
};

/// A goal state at p_W heading `yaw` on a path of signed curvature `curvature` [1/m] (> 0 turns
/// left): the trim state, rotated, with the coordinated-turn bank angle and body rates.
/// Bank: positive roll lowers the right wing (frames.hpp), so a left turn has roll < 0.
StateVector goal_state(const GoalShape& shape, const Eigen::Vector3d& p_W, double yaw,
                       double curvature);

/// A source of goals. Stateful: a pattern remembers its progress (which leg, which search point).
class ReferencePattern {
 public:
  virtual ~ReferencePattern() = default;
  /// The goal for a plan starting at swarm time t0 [s] from the predicted state x_start.
  virtual StateVector goal(double t0, const StateVector& x_start) = 0;
  /// A point on the pattern near which a plane can be launched, with its heading [rad].
  virtual void launch_pose(double fraction, Eigen::Vector3d* p_W, double* yaw) const = 0;
  /// A copy with the same progress (a simulator's speculative copy of a plane).
  virtual std::unique_ptr<ReferencePattern> clone() const = 0;
};

/// The box pattern: a 6.5 m x 4 m rectangle flown at constant speed, clockwise or
/// counter-clockwise. The paper flies four straight lines; here the corners can be rounded with
/// `corner_radius` (0: sharp) so that the goal's heading, bank and rates stay flyable (a goal
/// just past a sharp corner asks for a 90 degree heading change within the terminal box).
struct BoxPatternSettings {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< [m]
  double length_x = 6.5;       ///< side along x_W [m]
  double length_y = 4.0;       ///< side along y_W [m]
  double altitude = 2.0;       ///< z_W [m]
  double corner_radius = 1.5;  ///< [m], 0 <= r <= min(side)/2
  bool clockwise = false;      ///< seen from above
  /// Throws std::invalid_argument naming the field if inconsistent.
  void validate() const;
};

class BoxPattern final : public ReferencePattern {
 public:
  BoxPattern(BoxPatternSettings settings, GoalShape shape);

  /// Projects x_start onto the path (near the last progress), goal = lookahead * speed further.
  StateVector goal(double t0, const StateVector& x_start) override;
  void launch_pose(double fraction, Eigen::Vector3d* p_W, double* yaw) const override;
  std::unique_ptr<ReferencePattern> clone() const override;

  /// Point, heading and curvature at arc length s [m] (wrapped to the perimeter).
  void at(double s, Eigen::Vector3d* p_W, double* yaw, double* curvature) const;
  double perimeter() const { return perimeter_; }
  /// Arc length of the middle of edge `edge` (0 the first edge flown, then in flight order).
  double edge_middle(int edge) const;
  /// Arc length of the path point closest to p_W, searched within [from - 1, from + window] m,
  /// or over the whole path when from < 0.
  double project(const Eigen::Vector3d& p_W, double from, double window) const;
  double progress() const { return progress_; }

 private:
  struct Piece {
    Eigen::Vector2d start;  // [m]
    double yaw = 0.0;       // heading at the start [rad]
    double length = 0.0;    // [m]
    double curvature = 0.0; // [1/m], > 0 left
  };
  BoxPatternSettings settings_;
  GoalShape shape_;
  std::vector<Piece> pieces_;
  double perimeter_ = 0.0;
  double progress_ = -1.0;  // arc length of the last projection, -1 before the first
};

/// The search pattern: a seeded sequence of random points of a square grid (5.5 m x 5.5 m);
/// the goal lies one look-ahead arc toward the current point, turning at most
/// `max_heading_change` per goal; a point is reached within `capture_radius` or when passed
/// close by, and the next one is drawn at least `min_leg` away.
struct SearchPatternSettings {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< [m]
  double size = 5.5;                ///< side of the grid square [m]
  double spacing = 0.5;             ///< between grid points [m]
  double altitude = 2.0;            ///< z_W [m]
  double capture_radius = 0.6;      ///< [m]
  double pass_radius = 1.5;         ///< a point behind the plane within this counts as reached [m]
  double min_leg = 2.0;             ///< next point at least this far from the last [m]
  double max_heading_change = 1.6;  ///< per goal [rad]
  /// Goals stay inside the grid square grown by this margin: when the arc toward the target would
  /// end outside, it turns harder (up to max_escape_heading_change), toward the inside.
  double containment_margin = 0.5;  ///< [m]
  double max_escape_heading_change = 3.0;  ///< [rad]
  std::uint64_t seed = 1;
  void validate() const;
};

class SearchPattern final : public ReferencePattern {
 public:
  SearchPattern(SearchPatternSettings settings, GoalShape shape);

  StateVector goal(double t0, const StateVector& x_start) override;
  void launch_pose(double fraction, Eigen::Vector3d* p_W, double* yaw) const override;
  std::unique_ptr<ReferencePattern> clone() const override;

  /// The point currently sought (xy) and how many were reached.
  const Eigen::Vector2d& target() const { return target_; }
  int reached() const { return reached_; }

 private:
  Eigen::Vector2d draw_point(const Eigen::Vector2d& away_from);
  SearchPatternSettings settings_;
  GoalShape shape_;
  std::mt19937_64 rng_;
  Eigen::Vector2d target_ = Eigen::Vector2d::Zero();
  int reached_ = 0;
};

}  // namespace wingswarm::core
