#pragma once
// The simulated physical world of N planes (DESIGN.md, sim_world): each plane's truth integrated
// with the flight model (its parameters perturbed by the model error), Ornstein-Uhlenbeck gusts,
// mocap-like measurements, the servos that move the surfaces toward the commanded deflections,
// and, every physics step, airframe collisions, distances and the geofence. The one-process
// simulator and wingswarm-world both fly this class; it knows nothing of agents.

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "wingswarm/agent/agent_log.hpp"
#include "wingswarm/agent/run_folder.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/airframe_contact.hpp"
#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::sim {

using agent::RunFolder;
using agent::state_columns;

using agent::Event;

/// What the world measured of the whole flight.
struct WorldTotals {
  double min_distance = 0.0;        ///< smallest centre distance of any pair [m] (inf: 1 plane)
  double mean_closest_pair = 0.0;   ///< time mean of the closest pair's centre distance [m]
  double min_box_distance = 0.0;    ///< smallest airframe-box distance [m]
  double min_part_distance = 0.0;   ///< smallest distance between airframe parts [m]
  std::uint64_t collisions = 0;     ///< rising edges of airframe-part intersection
  std::uint64_t hull_contacts = 0;  ///< rising edges of airframe-box intersection
  std::uint64_t pair_crossings = 0; ///< pairs coming within 1 m (rising edges)
};

class World {
 public:
  /// Planes launched as the config says (seeded). run may be null (no run folder rows).
  World(const agent::SwarmConfig& config, const core::FlightModel& nominal, RunFolder* run);

  int planes() const { return static_cast<int>(planes_.size()); }
  double step() const { return dt_; }
  int mocap_every() const { return mocap_every_; }

  /// New mocap frames of every plane at time t (call every mocap_every() steps).
  void measure(double t);
  /// The last frame of plane i (from 0).
  const core::MeasuredState& measurement(int i) const { return planes_[i].mocap.last; }
  /// Servo rates and throttle for the next steps from a command (surfaces move toward the
  /// commanded deflection within the rate limit over one control period; throttle direct).
  void apply(int i, const core::ActuatorCommand& command, double period);
  /// Collisions, distances and the geofence at t; distances rows on control ticks.
  void check(double t, bool control_tick);
  /// The truth over one physics step.
  void integrate();
  /// One truth row of plane i at t.
  void log_truth(int i, double t);
  void event(double t, core::AgentId plane, core::AgentId other, Event e, double value);

  const core::StateVector& truth(int i) const { return planes_[i].x; }
  core::AgentId id(int i) const { return planes_[i].id; }
  bool down(int i) const { return planes_[i].down; }
  const core::GeofenceMonitor& fence(int i) const { return *planes_[i].fence; }
  WorldTotals totals() const;

 private:
  struct Mocap {
    bool has_previous = false;
    Eigen::Vector3d p_prev = Eigen::Vector3d::Zero();
    Eigen::Matrix3d r_prev = Eigen::Matrix3d::Identity();
    core::MeasuredState last;
    std::uint64_t frames = 0;
  };
  struct Plane {
    core::AgentId id = 0;
    core::StateVector x;  // truth, air-relative velocity
    core::InputVector u = core::InputVector::Zero();  // servo rates and throttle held
    Eigen::Vector3d wind = Eigen::Vector3d::Zero();
    std::mt19937_64 mocap_rng, wind_rng;
    Mocap mocap;
    std::unique_ptr<core::FlightModel> truth_model;
    std::optional<core::GeofenceMonitor> fence;
    std::uint64_t last_altitude_violations = 0, last_geofence_violations = 0;
    bool down = false;  // hit the floor: removed from the world
    Eigen::Vector3d ground_velocity() const;
  };

  const agent::SwarmConfig& config_;
  RunFolder* run_;
  core::AirframeBox box_;
  core::AirframeShape airframe_;
  double dt_;
  int mocap_every_;
  double gust_decay_, gust_kick_;
  std::vector<Plane> planes_;
  WorldTotals totals_;
  std::map<std::pair<int, int>, bool> in_contact_, in_hull_contact_, in_crossing_;
  double closest_sum_ = 0.0;
  std::uint64_t closest_samples_ = 0;
};

/// Truth parameters scaled by 1 + U(-e, e) each (mass, inertia, plate areas, thrust), with the
/// principal moments kept physical.
core::AircraftParameters perturbed(core::AircraftParameters p, double e, std::mt19937_64& rng);


}  // namespace wingswarm::sim
