#include "wingswarm/core/aircraft.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::core {

namespace {

void require(bool ok, const std::string& origin, const std::string& field, double value,
             const std::string& what) {
  if (!ok) {
    std::ostringstream os;
    os << origin << ": " << field << ": " << what << " (value: " << value << ")";
    throw std::invalid_argument(os.str());
  }
}

SurfaceOrientation parse_orientation(const ConfigNode& n) {
  const std::string s = n.string();
  if (s == "horizontal") return SurfaceOrientation::kHorizontal;
  if (s == "vertical") return SurfaceOrientation::kVertical;
  n.fail("orientation must be horizontal or vertical");
}

SurfaceActuator parse_actuator(const ConfigNode& n) {
  const std::string s = n.string();
  if (s == "none") return SurfaceActuator::kNone;
  if (s == "aileron_right") return SurfaceActuator::kAileronRight;
  if (s == "aileron_left") return SurfaceActuator::kAileronLeft;
  if (s == "elevator") return SurfaceActuator::kElevator;
  if (s == "rudder") return SurfaceActuator::kRudder;
  n.fail("actuator must be none, aileron_right, aileron_left, elevator or rudder");
}

}  // namespace

void AircraftParameters::validate(const std::string& origin) const {
  require(std::isfinite(mass) && mass > 0.0, origin, "mass", mass, "must be positive");
  require(gravity > 0.0, origin, "gravity", gravity, "must be positive");
  require(air_density >= 0.0, origin, "air_density", air_density, "must not be negative");
  require(thrust_a < 0.0, origin, "thrust.a", thrust_a, "must be negative (a stable first-order lag)");
  require(thrust_b > 0.0, origin, "thrust.b", thrust_b, "must be positive");
  require(prop_disk_area > 0.0, origin, "propeller.disk_area", prop_disk_area, "must be positive");
  require(deflection_limit > 0.0 && deflection_limit < 1.5, origin, "limits.deflection",
          deflection_limit, "must be in (0, 1.5) rad");
  require(surface_rate_limit > 0.0, origin, "limits.surface_rate", surface_rate_limit,
          "must be positive");
  require(span > 0.0 && length > 0.0 && height > 0.0, origin, "airframe box", span,
          "span, length and height must be positive");
  require(airspeed_epsilon > 0.0, origin, "airspeed_epsilon", airspeed_epsilon, "must be positive");
  require(thrust_epsilon > 0.0, origin, "thrust_epsilon", thrust_epsilon, "must be positive");
  // Inertia: symmetric, positive definite, and physically realisable (triangle inequality of the
  // principal moments).
  require(inertia.allFinite() && (inertia - inertia.transpose()).norm() <= 1e-12 * inertia.norm(),
          origin, "inertia", inertia(0, 1), "must be a finite symmetric matrix");
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(inertia);
  const Eigen::Vector3d l = eig.eigenvalues();
  require(l.minCoeff() > 0.0, origin, "inertia", l.minCoeff(),
          "must be positive definite (smallest eigenvalue shown)");
  require(l(0) + l(1) >= l(2) * (1.0 - 1e-9), origin, "inertia", l(2),
          "principal moments violate the triangle inequality (largest shown)");
  require(!surfaces.empty(), origin, "surfaces", 0.0, "at least one surface is needed");
  for (const Surface& s : surfaces) {
    require(s.area > 0.0, origin, "surfaces." + s.name + ".area", s.area, "must be positive");
    require(s.area_factor > 0.0, origin, "surfaces." + s.name + ".area_factor", s.area_factor,
            "must be positive");
    require(s.backwash >= 0.0, origin, "surfaces." + s.name + ".backwash", s.backwash,
            "must not be negative");
    require(s.r_h_B.allFinite() && s.r_s_S.allFinite(), origin, "surfaces." + s.name + ".position",
            0.0, "must be finite");
  }
}

AircraftParameters parse_aircraft(const std::string& yaml_text, const std::string& origin) {
  const ConfigNode root = ConfigNode::parse(yaml_text, origin);
  root.expect_only({"name", "description", "frame", "mass", "inertia", "gravity", "air_density",
                    "thrust", "propeller", "limits", "airframe_box", "airframe_parts", "smoothing",
                    "surfaces"});
  AircraftParameters p;
  p.name = root.string_or("name", origin);
  p.mass = root.number("mass");
  if (p.mass <= 0.0) root["mass"].fail("mass must be positive");

  const ConfigNode inertia = root["inertia"];
  const YAML::Node iv = inertia.yaml().IsMap() ? inertia.yaml()["value"] : inertia.yaml();
  if (iv.IsSequence() && iv.size() == 3 && iv[0].IsScalar()) {
    p.inertia = inertia.vector(3).asDiagonal();
  } else if (iv.IsSequence() && iv.size() == 3) {
    for (int r = 0; r < 3; ++r) {
      const Eigen::VectorXd row =
          ConfigNode(iv[r], origin, inertia.path() + "[" + std::to_string(r) + "]").vector(3);
      p.inertia.row(r) = row.transpose();
    }
  } else {
    inertia.fail("expected 3 principal moments [Jxx, Jyy, Jzz] or a 3x3 matrix");
  }
  {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(p.inertia);
    if ((p.inertia - p.inertia.transpose()).norm() > 1e-12 || eig.eigenvalues().minCoeff() <= 0.0) {
      inertia.fail("inertia must be symmetric positive definite");
    }
  }
  p.gravity = root.number_in_or("gravity", 0.1, 100.0, p.gravity);
  p.air_density = root.number_in_or("air_density", 0.0, 2.0, p.air_density);

  const ConfigNode thrust = root["thrust"];
  thrust.expect_only({"a", "b"});
  p.thrust_a = thrust.number("a");
  if (p.thrust_a >= 0.0) thrust["a"].fail("a_t must be negative (a stable first-order lag)");
  p.thrust_b = thrust.number("b");
  if (p.thrust_b <= 0.0) thrust["b"].fail("b_t must be positive");

  const ConfigNode prop = root["propeller"];
  prop.expect_only({"disk_area", "position"});
  p.prop_disk_area = prop.number("disk_area");
  if (p.prop_disk_area <= 0.0) prop["disk_area"].fail("disk area must be positive");
  p.prop_position_B = prop.vector("position", 3);

  if (root.has("limits")) {
    const ConfigNode lim = root["limits"];
    lim.expect_only({"deflection", "surface_rate"});
    p.deflection_limit = lim.number_in_or("deflection", 0.01, 1.5, p.deflection_limit);
    p.surface_rate_limit = lim.number_in_or("surface_rate", 0.01, 100.0, p.surface_rate_limit);
  }
  if (root.has("airframe_box")) {
    const ConfigNode box = root["airframe_box"];
    box.expect_only({"span", "length", "height"});
    p.span = box.number_in("span", 0.01, 10.0);
    p.length = box.number_in("length", 0.01, 10.0);
    p.height = box.number_in("height", 0.001, 10.0);
  }
  if (root.has("airframe_parts")) {
    const ConfigNode parts = root["airframe_parts"];
    if (!parts.is_sequence() || parts.size() == 0) parts.fail("expected a list of boxes");
    const Eigen::Vector3d half_box = 0.5 * Eigen::Vector3d(p.length, p.span, p.height);
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const ConfigNode node = parts.at(i);
      node.expect_only({"name", "centre", "size", "source"});
      node.source();  // validates the tag when present
      AirframePart part;
      part.name = node.string("name");
      part.centre_B = node.vector("centre", 3);
      part.size = node.vector("size", 3);
      if (!part.centre_B.allFinite() || !part.size.allFinite() || part.size.minCoeff() <= 0.0) {
        node["size"].fail("part " + part.name + ": centre must be finite and every size positive");
      }
      // Inside the airframe box: the box stays a bound of the shape (its hull).
      const Eigen::Vector3d reach = part.centre_B.cwiseAbs() + 0.5 * part.size;
      if ((reach - half_box).maxCoeff() > 1e-9) {
        node["size"].fail("part " + part.name + " reaches outside airframe_box");
      }
      p.airframe_parts.push_back(part);
    }
  }
  if (root.has("smoothing")) {
    const ConfigNode sm = root["smoothing"];
    sm.expect_only({"airspeed", "thrust"});
    p.airspeed_epsilon = sm.number_in_or("airspeed", 1e-9, 0.1, p.airspeed_epsilon);
    p.thrust_epsilon = sm.number_in_or("thrust", 1e-9, 0.1, p.thrust_epsilon);
  }

  const ConfigNode surfaces = root["surfaces"];
  if (!surfaces.is_sequence() || surfaces.size() == 0) surfaces.fail("expected a list of surfaces");
  for (std::size_t i = 0; i < surfaces.size(); ++i) {
    const ConfigNode s = surfaces.at(i);
    s.expect_only({"name", "area", "area_factor", "position", "orientation", "actuator",
                   "cp_offset", "backwash"});
    Surface surface;
    surface.name = s.string("name");
    surface.area = s.number("area");
    if (surface.area <= 0.0) s["area"].fail("area must be positive");
    surface.area_factor = s.number_or("area_factor", 1.0);
    if (surface.area_factor <= 0.0) s["area_factor"].fail("area factor must be positive");
    surface.r_h_B = s.vector("position", 3);
    surface.orientation = parse_orientation(s["orientation"]);
    surface.actuator = s.has("actuator") ? parse_actuator(s["actuator"]) : SurfaceActuator::kNone;
    if (s.has("cp_offset")) surface.r_s_S = s.vector("cp_offset", 3);
    surface.backwash = s.number_or("backwash", 0.0);
    if (surface.backwash < 0.0) s["backwash"].fail("backwash coefficient must not be negative");
    const bool vertical_actuator = surface.actuator == SurfaceActuator::kRudder;
    if (surface.actuator != SurfaceActuator::kNone &&
        vertical_actuator != (surface.orientation == SurfaceOrientation::kVertical)) {
      s["orientation"].fail("the rudder is vertical; ailerons and elevator are horizontal");
    }
    p.surfaces.push_back(surface);
  }
  try {
    p.validate(origin);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
  return p;
}

AircraftParameters load_aircraft(const std::string& path) {
  const ConfigNode doc = ConfigNode::load_file(path);
  YAML::Emitter out;
  out << doc.yaml();
  return parse_aircraft(out.c_str(), path);
}

std::string default_aircraft_file() {
  if (const char* dir = std::getenv("WINGSWARM_CONFIG_DIR"); dir != nullptr && *dir != '\0') {
    return std::string(dir) + "/aircraft/edge540.yaml";
  }
  return std::string(WINGSWARM_CONFIG_DIR) + "/aircraft/edge540.yaml";
}

}  // namespace wingswarm::core
