#pragma once
// The flight volume: the 8 m x 8 m capture area and an altitude band. Used as constraints (the
// planner's position bounds) and as a monitor (violations counted from truth). World frame W [m].

#include <Eigen/Core>

#include <cstdint>

namespace wingswarm::core {

struct PlannerSettings;

struct Geofence {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< of the capture area [m]
  double size_x = 8.0;   ///< side along x_W [m]
  double size_y = 8.0;   ///< side along y_W [m]
  double z_min = 0.5;    ///< lowest allowed altitude [m]
  double z_max = 4.0;    ///< highest allowed altitude [m]

  /// Throws std::invalid_argument naming the field if the volume is empty.
  void validate() const;
  bool horizontal_inside(const Eigen::Vector3d& p_W) const;
  bool altitude_inside(const Eigen::Vector3d& p_W) const;
  /// Signed distance to the nearest face, > 0 inside [m].
  double margin(const Eigen::Vector3d& p_W) const;
  /// Sets the planner's position bounds to the volume shrunk by `inset` [m] on every face.
  void constrain(PlannerSettings* planner, double inset) const;
};

/// Counts geofence and altitude violations along a trajectory: one violation per excursion
/// (entering the violated region), plus time outside and the worst excursion.
class GeofenceMonitor {
 public:
  explicit GeofenceMonitor(Geofence fence) : fence_(fence) {}

  /// One sample of the true position at time t [s]; dt is the time it stands for [s].
  void update(double t, double dt, const Eigen::Vector3d& p_W);

  std::uint64_t altitude_violations() const { return altitude_violations_; }
  std::uint64_t horizontal_violations() const { return horizontal_violations_; }
  double time_outside() const { return time_outside_; }     ///< [s]
  double worst_excursion() const { return worst_; }         ///< largest -margin, >= 0 [m]
  double first_violation_time() const { return first_; }    ///< [s], < 0 if none
  const Geofence& fence() const { return fence_; }

 private:
  Geofence fence_;
  bool altitude_out_ = false;
  bool horizontal_out_ = false;
  std::uint64_t altitude_violations_ = 0;
  std::uint64_t horizontal_violations_ = 0;
  double time_outside_ = 0.0;
  double worst_ = 0.0;
  double first_ = -1.0;
};

}  // namespace wingswarm::core
