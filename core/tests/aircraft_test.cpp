#include "wingswarm/core/aircraft.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::core {
namespace {

std::string default_text() {
  std::ifstream in(default_aircraft_file());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Replaces the first line matching `pattern` in the default file with `line`.
std::string edited(const std::string& pattern, const std::string& line) {
  return std::regex_replace(default_text(), std::regex(pattern), line,
                            std::regex_constants::format_first_only);
}

std::string error_of(const std::string& text) {
  try {
    parse_aircraft(text, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Aircraft, DefaultFileLoadsThePublishedEdge540Numbers) {
  const AircraftParameters p = load_aircraft(default_aircraft_file());
  EXPECT_DOUBLE_EQ(p.mass, 0.120);
  EXPECT_DOUBLE_EQ(p.thrust_a, -4.9167);
  EXPECT_DOUBLE_EQ(p.thrust_b, 9.6466);
  EXPECT_NEAR(p.max_thrust(), 1.962, 1e-3);
  EXPECT_EQ(p.surfaces.size(), 10u);
  EXPECT_DOUBLE_EQ(p.inertia(1, 1), 2.2e-3);
}

TEST(Aircraft, MissingKeyNamesFileAndKey) {
  const std::string e = error_of(edited("mass: .*\\n", ""));
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("mass: missing key"), std::string::npos) << e;
}

TEST(Aircraft, WrongTypeNamesKeyAndValue) {
  const std::string e = error_of(edited("mass: .*\\n", "mass: heavy\n"));
  EXPECT_NE(e.find("mass"), std::string::npos) << e;
  EXPECT_NE(e.find("heavy"), std::string::npos) << e;
}

TEST(Aircraft, NegativeMassIsRejected) {
  const std::string e = error_of(edited("mass: .*\\n", "mass: -0.12\n"));
  EXPECT_NE(e.find("mass must be positive"), std::string::npos) << e;
  EXPECT_NE(e.find("-0.12"), std::string::npos) << e;
}

TEST(Aircraft, NonPositiveDefiniteInertiaIsRejected) {
  std::string e = error_of(edited("inertia: .*\\n", "inertia: [9.0e-4, -2.2e-3, 3.0e-3]\n"));
  EXPECT_NE(e.find("inertia"), std::string::npos) << e;
  EXPECT_NE(e.find("positive definite"), std::string::npos) << e;
  e = error_of(edited("inertia: .*\\n", "inertia: [[1, 2, 0], [2, 1, 0], [0, 0, 1]]\n"));
  EXPECT_NE(e.find("positive definite"), std::string::npos) << e;
  // Positive definite but not a rigid body's: Jzz > Jxx + Jyy.
  e = error_of(edited("inertia: .*\\n", "inertia: [1.0e-4, 1.0e-4, 3.0e-3]\n"));
  EXPECT_NE(e.find("triangle inequality"), std::string::npos) << e;
}

TEST(Aircraft, UnknownKeysAndBadSourcesAreCaught) {
  EXPECT_NE(error_of(default_text() + "masss: 1\n").find("unknown key 'masss'"), std::string::npos);
  const std::string e = error_of(edited("mass: .*\\n", "mass: {value: 0.12, source: guessed}\n"));
  EXPECT_NE(e.find("source must be one of"), std::string::npos) << e;
}

TEST(Aircraft, MissingFileAndBrokenYamlGiveClearErrors) {
  try {
    load_aircraft("/nonexistent/plane.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/plane.yaml: cannot open"), std::string::npos);
  }
  EXPECT_NE(error_of("mass: [1, 2").find("not valid YAML"), std::string::npos);
}

TEST(Aircraft, SurfaceErrorsNameTheSurfaceEntry) {
  const std::string e = error_of(edited("orientation: vertical\\n    actuator: rudder",
                                        "orientation: sideways\n    actuator: rudder"));
  EXPECT_NE(e.find("surfaces[9].orientation"), std::string::npos) << e;
  EXPECT_NE(e.find("sideways"), std::string::npos) << e;
}

TEST(Aircraft, AirframePartsLoadAndMustLieInsideTheAirframeBox) {
  const AircraftParameters p = parse_aircraft(default_text(), "edge540.yaml");
  ASSERT_EQ(p.airframe_parts.size(), 5u);
  EXPECT_EQ(p.airframe_parts[0].name, "wing");
  EXPECT_DOUBLE_EQ(p.airframe_parts[0].size.y(), p.span);

  // A 0.25 m tailplane centred 0.2 m off the axis reaches 0.325 m, past the 0.305 m half span.
  std::string e = error_of(edited("name: tailplane, centre: \\[-0.24, 0.0, 0.0\\]",
                                  "name: tailplane, centre: [-0.24, 0.2, 0.0]"));
  EXPECT_NE(e.find("airframe_parts[3]"), std::string::npos) << e;
  EXPECT_NE(e.find("tailplane reaches outside airframe_box"), std::string::npos) << e;

  e = error_of(edited("size: \\[0.05, 0.18, 0.15\\]", "size: [0.05, -0.18, 0.15]"));
  EXPECT_NE(e.find("airframe_parts[2]"), std::string::npos) << e;
  EXPECT_NE(e.find("every size positive"), std::string::npos) << e;

  e = error_of(edited("name: wing, centre:", "name: wing, colour: red, centre:"));
  EXPECT_NE(e.find("colour"), std::string::npos) << e;

  e = error_of(edited("airframe_parts:\n(  - .*\n)+", "airframe_parts: []\n"));
  EXPECT_NE(e.find("airframe_parts: expected a list of boxes"), std::string::npos) << e;
}

}  // namespace
}  // namespace wingswarm::core
