#pragma once
// Collision between airframes: each plane is an oriented box of length x span x height (body
// axes x, y, z of frames.hpp, centred on the centre of mass), tested with FCL.

#include <Eigen/Core>

namespace wingswarm::core {

struct AircraftParameters;

/// One airframe's pose: position of the centre of mass in W [m] and R_WB.
struct AirframePose {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r_WB = Eigen::Matrix3d::Identity();
};

/// Box dimensions of an airframe [m].
struct AirframeBox {
  double length = 0.60;  ///< along x_B
  double span = 0.61;    ///< along y_B
  double height = 0.15;  ///< along z_B
  static AirframeBox of(const AircraftParameters& aircraft);
};

/// True when the two oriented boxes intersect (touching counts).
bool airframes_intersect(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b);

/// Smallest distance between the two boxes' surfaces, 0 when they intersect [m].
double airframe_distance(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b);

}  // namespace wingswarm::core
