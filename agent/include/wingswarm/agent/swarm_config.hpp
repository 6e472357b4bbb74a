#pragma once
// A swarm's scenario file: the pattern, the world, the message model and every agent's planning
// settings, one YAML document that the one-process simulator, wingswarm-world and every
// wingswarm-agent read alike (and that a run folder keeps as config.yaml). Its fields are one
// table (config_fields): the loader reads it, to_yaml writes it, and `--set key=value` on a
// command line overrides any of it, so a setting is written down once.
//
// plane_setup() derives one plane's pattern, launch pose and agent settings from it, so that an
// agent process and the simulator build the very same agent for plane i.

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "wingswarm/agent/planning_agent.hpp"
#include "wingswarm/core/flight_model.hpp"
#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/scenario.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::agent {

/// Which pattern, how many planes, how long.
struct ScenarioSettings {
  std::string name = "box";     ///< box | search
  int planes = 3;               ///< [1, 16]
  double duration = 120.0;      ///< [s]
  double altitude = 2.0;        ///< of plane 1's pattern [m]
  double altitude_step = 0.2;   ///< each next plane's pattern this much higher [m]
  double corner_radius = 1.5;   ///< box corners [m]
};

/// The simulated physical world.
struct WorldSettings {
  double physics_step = 0.005;     ///< RK4 step of the truth, collision checks [s]
  double mocap_rate = 100.0;       ///< pose samples per second [Hz]
  double position_noise = 5e-4;    ///< mocap position noise, sigma per axis [m]
  double attitude_noise = 2e-3;    ///< mocap attitude noise, sigma per body axis [rad]
  double model_error = 0.05;       ///< truth parameters scaled by 1 + U(-e, e) each [-], < 0.5
  double gust_sigma = 0.1;         ///< wind per axis, stationary sigma (Ornstein-Uhlenbeck) [m/s]
  double gust_time_constant = 1.0; ///< [s]
  double launch_position_noise = 0.05;  ///< sigma per axis of the throw position [m]
  double launch_speed_noise = 0.2;      ///< sigma of the throw speed [m/s]
  double launch_attitude_noise = 0.05;  ///< sigma per Euler angle of the throw [rad]
  double launch_lead = 0.4;        ///< throws start this far before the activation plane [m]
};

/// The one-process simulator's model of plans between planes: each (plan, receiver) message is
/// lost with probability `loss`; else it arrives after delay + U(0, jitter), or, with probability
/// `reorder`, reorder_hold later still. Distributed flights have a real network instead.
struct MessageSettings {
  double loss = 0.0;    ///< probability that one receiver misses one plan [-]
  double delay = 0.01;  ///< transport delay [s] (>= one physics step)
  double jitter = 0.0;  ///< extra delay, uniform in [0, jitter] [s]
  double reorder = 0.0; ///< probability that a message is held back by reorder_hold [-]
  double reorder_hold = 0.25;  ///< [s], > T makes it arrive after the sender's next plan
};

/// Faults a distributed flight's network is given (wingswarm fly --hosts netns, Docker): loss
/// dropped by nftables on each selected agent's host, delay and reordering added on the agents'
/// receive path of peers' plans (what the network there cannot add), and a link cut. The
/// one-process simulator ignores these (it has `MessageSettings`).
struct NetworkSettings {
  double loss_plan = 0.0;     ///< peers' plan datagrams dropped [-]
  double loss_state = 0.0;    ///< the world's state (and clock) datagrams to an agent dropped [-]
  double loss_command = 0.0;  ///< an agent's command and status datagrams to the world dropped [-]
  /// Where plan loss applies on the selected hosts: "in" (received), "out" (sent) or "both".
  std::string loss_direction = "in";
  std::string loss_agents = "all";  ///< "all" or ids, e.g. "1,3": the hosts given the loss
  MessageSettings receive{0.0, 0.0, 0.0, 0.0, 0.25};  ///< receive-path delay model (loss unused)
  int cut_agent = 0;          ///< this agent's link goes down (0: none)
  double cut_start = 0.0;     ///< [s] after the flight starts
  double cut_seconds = 0.0;   ///< [s]
  /// Whether agent `id`'s host is given the loss.
  bool loss_on(int id) const;
  bool any_loss() const { return loss_plan > 0.0 || loss_state > 0.0 || loss_command > 0.0; }
};

struct SwarmConfig {
  std::string aircraft_file;
  std::uint64_t seed = 1;       ///< of every random draw
  ScenarioSettings scenario;
  WorldSettings world;
  MessageSettings messages;
  NetworkSettings network;
  PlanningAgentSettings agent;  ///< every plane's, before plane_setup() tailors it
  core::Geofence geofence;
  double geofence_inset = 0.35;      ///< planner position bounds this far inside the fence [m]
  double tracking_threshold = 0.35;  ///< rho, for the tracking-error statistic [m]
  /// Goals are moved off peers' plans that pass within separation + this of them [m].
  double goal_clearance_margin = 0.4;
  /// Replanning phases: plane i (from 0) replans at (i mod G) T / G + m T; 0: one phase per plane.
  int replan_phases = 0;
  bool fallback_to_pattern_altitude = true;  ///< the fallback flies back to the pattern altitude
  double fallback_return_margin = 1.0;  ///< fallback turns back this close to the fence [m]
  /// A distributed agent in real time sends each plan this many times, one control cycle apart
  /// (same number and stamp; receivers keep the first): a plan is lost only if every copy is.
  int plan_copies = 2;
  std::string out_dir;                  ///< run folder; empty: none (not in the file)

  /// Defaults for an airframe: planner defaults at 0.9 m separation, the geofence as bounds,
  /// no CPU-time budget (virtual time: the budget is the iteration limit).
  static SwarmConfig defaults(const std::string& aircraft_file);
  /// @throws std::invalid_argument naming the field.
  void validate() const;
};

/// One setting of the file: its dotted key, meaning and unit, and how it is read and written.
struct ConfigField {
  std::string key;   ///< e.g. "world.model_error"
  std::string help;  ///< meaning, unit
  std::function<void(const core::ConfigNode& parent, const std::string& name)> read;
  std::function<std::string()> write;  ///< the value as YAML (flow style)
};
/// The table, bound to c (its entries write into c).
std::vector<ConfigField> config_fields(SwarmConfig& c);

/// Reads a scenario file on top of the defaults for its aircraft_file (or the default aircraft).
/// Unknown keys are refused. @throws core::ConfigError naming the file, key and value.
SwarmConfig load_swarm_config(const std::string& path);
/// Sets one field from text, as `--set key=value` does. @throws core::ConfigError.
void set_field(SwarmConfig* c, const std::string& key_equals_value);
/// The whole table as YAML, one commented line a field (config.yaml).
std::string to_yaml(const SwarmConfig& c);

/// One plane, as its agent and the world need it.
struct PlaneSetup {
  core::AgentId id = 0;                 ///< index + 1
  PlanningAgentSettings settings;       ///< tailored: phase, activation plane, fallback
  std::unique_ptr<core::ReferencePattern> pattern;
  Eigen::Vector3d p_launch = Eigen::Vector3d::Zero();  ///< point on the pattern thrown toward [m]
  double yaw = 0.0;                     ///< launch heading [rad]
  double altitude = 0.0;                ///< of its pattern [m]
};
/// Plane `index` (from 0) of the swarm. @throws std::invalid_argument without trim at cruise.
PlaneSetup plane_setup(const SwarmConfig& c, const core::FlightModel& nominal, int index);

/// Random streams: one per (seed, plane, purpose), so that changing one plane or one noise
/// source leaves the others' draws alone.
enum class Purpose : std::uint64_t { kModel = 1, kLaunch, kMocap, kWind, kMessages, kSearch };
std::mt19937_64 random_stream(std::uint64_t seed, std::uint64_t plane, Purpose purpose);

}  // namespace wingswarm::agent
