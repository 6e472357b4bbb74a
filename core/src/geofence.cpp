#include "wingswarm/core/geofence.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "wingswarm/core/trajectory_optimizer.hpp"

namespace wingswarm::core {

void Geofence::validate() const {
  if (!(size_x > 0.0) || !(size_y > 0.0)) {
    throw std::invalid_argument("geofence: size_x and size_y must be > 0");
  }
  if (!(z_max > z_min)) throw std::invalid_argument("geofence: need z_min < z_max");
  if (!center.allFinite()) throw std::invalid_argument("geofence: center must be finite");
}

bool Geofence::horizontal_inside(const Eigen::Vector3d& p_W) const {
  return std::abs(p_W.x() - center.x()) <= 0.5 * size_x &&
         std::abs(p_W.y() - center.y()) <= 0.5 * size_y;
}

bool Geofence::altitude_inside(const Eigen::Vector3d& p_W) const {
  return p_W.z() >= z_min && p_W.z() <= z_max;
}

double Geofence::margin(const Eigen::Vector3d& p_W) const {
  return std::min({0.5 * size_x - std::abs(p_W.x() - center.x()),
                   0.5 * size_y - std::abs(p_W.y() - center.y()), p_W.z() - z_min,
                   z_max - p_W.z()});
}

void Geofence::constrain(PlannerSettings* planner, double inset) const {
  planner->x_min(0) = center.x() - 0.5 * size_x + inset;
  planner->x_max(0) = center.x() + 0.5 * size_x - inset;
  planner->x_min(1) = center.y() - 0.5 * size_y + inset;
  planner->x_max(1) = center.y() + 0.5 * size_y - inset;
  planner->x_min(2) = z_min + inset;
  planner->x_max(2) = z_max - inset;
}

void GeofenceMonitor::update(double t, double dt, const Eigen::Vector3d& p_W) {
  const bool alt_out = !fence_.altitude_inside(p_W);
  const bool hor_out = !fence_.horizontal_inside(p_W);
  if (alt_out && !altitude_out_) ++altitude_violations_;
  if (hor_out && !horizontal_out_) ++horizontal_violations_;
  if ((alt_out || hor_out) && first_ < 0.0) first_ = t;
  if (alt_out || hor_out) {
    time_outside_ += dt;
    worst_ = std::max(worst_, -fence_.margin(p_W));
  }
  altitude_out_ = alt_out;
  horizontal_out_ = hor_out;
}

}  // namespace wingswarm::core
