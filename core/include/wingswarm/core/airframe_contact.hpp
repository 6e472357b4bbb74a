#pragma once
// Collision between airframes, tested with FCL. Each plane is an oriented box of length x span x
// height (body axes x, y, z of frames.hpp, centred on the centre of mass): the airframe box. An
// airframe shape is finer: convex parts (boxes) inside that box, such as the wing, the fuselage,
// the propeller disk and the tail; the box is the shape's hull. Two airframes collide when parts
// of theirs intersect; their hulls touching is a near miss, reported beside it.

#include <Eigen/Core>

#include <vector>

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
  /// Radius of the sphere about the box's centre through its corners [m].
  double circumradius() const;
};

/// The collision shape: parts, each a box with edges along the body axes centred at centre_B,
/// and the hull (the airframe box, centred on the centre of mass). The aircraft loader keeps the
/// parts inside the hull; the checks below do not rely on it.
struct AirframeShape {
  struct Part {
    Eigen::Vector3d centre_B = Eigen::Vector3d::Zero();
    AirframeBox box;
  };
  AirframeBox hull;
  std::vector<Part> parts;  ///< never empty: the hull itself when the aircraft names no parts

  /// The aircraft's airframe_parts, or its airframe box alone.
  static AirframeShape of(const AircraftParameters& aircraft);
  /// A shape of one part, the box itself.
  static AirframeShape box_only(const AirframeBox& box);
  /// Radius of a sphere about the centre of mass that holds every part [m].
  double bounding_radius() const;
};

/// True when the two oriented boxes intersect (touching counts).
bool airframes_intersect(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b);

/// Smallest distance between the two boxes' surfaces, 0 when they intersect [m].
double airframe_distance(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b);

/// True when a part of one shape intersects a part of the other (touching counts).
bool airframes_intersect(const AirframeShape& shape_a, const AirframePose& a,
                         const AirframeShape& shape_b, const AirframePose& b);

/// Smallest distance between the two shapes' parts, 0 when they intersect [m].
double airframe_distance(const AirframeShape& shape_a, const AirframePose& a,
                         const AirframeShape& shape_b, const AirframePose& b);

}  // namespace wingswarm::core
