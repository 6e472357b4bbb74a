#pragma once
// Airframe parameters of the flat-plate model, loaded from a YAML aircraft file in which every
// number carries its source (published, estimated or measured). Geometry in body frame B (FLU).

#include <Eigen/Core>

#include <string>
#include <vector>

namespace wingswarm::core {

/// Where a number comes from.
enum class Source { kPublished, kEstimated, kMeasured, kDerived };

/// Which body axis a surface's normal lies along at zero deflection.
enum class SurfaceOrientation {
  kHorizontal,  ///< normal along z_B (wing, horizontal tail, ailerons, elevator)
  kVertical,    ///< normal along y_B (vertical fuselage, fin, rudder)
};

/// Which deflection state moves a surface.
enum class SurfaceActuator { kNone, kAileronRight, kAileronLeft, kElevator, kRudder };

/// One flat plate.
struct Surface {
  std::string name;
  double area = 0.0;         ///< geometric area [m^2]
  double area_factor = 1.0;  ///< empirical factor on the area [-]
  Eigen::Vector3d r_h_B = Eigen::Vector3d::Zero();  ///< hinge (actuated) or centroid in B [m]
  SurfaceOrientation orientation = SurfaceOrientation::kHorizontal;
  SurfaceActuator actuator = SurfaceActuator::kNone;
  /// Hinge to centre of pressure in the surface frame [m] (zero for fixed surfaces).
  Eigen::Vector3d r_s_S = Eigen::Vector3d::Zero();
  double backwash = 0.0;     ///< propeller backwash coefficient gamma [-]

  double effective_area() const { return area * area_factor; }
};

/// One convex part of the airframe's collision shape: a box with edges along the body axes.
struct AirframePart {
  std::string name;
  Eigen::Vector3d centre_B = Eigen::Vector3d::Zero();  ///< box centre in B [m]
  Eigen::Vector3d size = Eigen::Vector3d::Zero();      ///< edge lengths along x_B, y_B, z_B [m]
};

/// Everything the flight model needs.
struct AircraftParameters {
  std::string name = "unnamed";
  double mass = 0.0;                                   ///< [kg]
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();   ///< J about the centre of mass, in B [kg m^2]
  double gravity = 9.81;                               ///< [m/s^2]
  double air_density = 1.2;                            ///< rho [kg/m^3]
  double thrust_a = 0.0;             ///< a_t in d(delta_t)/dt = a_t delta_t + b_t u_t [1/s]
  double thrust_b = 0.0;             ///< b_t [N/s]
  double prop_disk_area = 0.0;       ///< S_disk [m^2]
  Eigen::Vector3d prop_position_B = Eigen::Vector3d::Zero();  ///< propeller hub in B [m]
  std::vector<Surface> surfaces;
  double deflection_limit = 0.75;    ///< |delta| bound on every surface [rad]
  double surface_rate_limit = 10.0;  ///< |d delta/dt| bound [rad/s]
  double span = 0.61;                ///< airframe box for collision checks [m]
  double length = 0.60;              ///< [m]
  double height = 0.15;              ///< [m]
  /// The finer collision shape: boxes inside the airframe box (wing, fuselage, propeller disk,
  /// tail); empty: the airframe box is the shape.
  std::vector<AirframePart> airframe_parts;
  /// Smoothing speed in the norms |v|_eps = sqrt(|v|^2 + eps^2) [m/s], keeps the model
  /// differentiable at zero airspeed; it changes forces by O(rho S v eps).
  double airspeed_epsilon = 1e-3;
  /// Smoothing thrust of the positive part max(delta_t, 0) in the backwash [N].
  double thrust_epsilon = 1e-4;

  double max_thrust() const { return -thrust_b / thrust_a; }  ///< static thrust at u_t = 1 [N]

  /// Throws std::invalid_argument naming the field if the parameters are not physical.
  void validate(const std::string& origin = "aircraft parameters") const;
};

/// Loads an aircraft file. @throws std::runtime_error naming the file, the key and the bad value.
AircraftParameters load_aircraft(const std::string& path);

/// Parses aircraft YAML text; `origin` names it in error messages.
AircraftParameters parse_aircraft(const std::string& yaml_text, const std::string& origin);

/// The project's default aircraft file (the 24-inch Edge 540).
std::string default_aircraft_file();

}  // namespace wingswarm::core
