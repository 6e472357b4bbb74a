#include "wingswarm/agent/swarm_config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <stdexcept>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::agent {
namespace {

std::string number_text(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

// Builders of table entries, one per kind of value.
ConfigField number(std::string key, double* v, double lo, double hi, std::string help) {
  return {std::move(key), std::move(help),
          [v, lo, hi](const core::ConfigNode& n, const std::string& k) { *v = n.number_in(k, lo, hi); },
          [v] { return number_text(*v); }};
}

ConfigField integer(std::string key, int* v, int lo, int hi, std::string help) {
  return {std::move(key), std::move(help),
          [v, lo, hi](const core::ConfigNode& n, const std::string& k) {
            const double x = n.number_in(k, lo, hi);
            if (x != std::round(x)) n[k].fail("expected a whole number");
            *v = static_cast<int>(x);
          },
          [v] { return std::to_string(*v); }};
}

ConfigField count(std::string key, std::uint64_t* v, std::string help) {
  return {std::move(key), std::move(help),
          [v](const core::ConfigNode& n, const std::string& k) {
            const double x = n.number_in(k, 0.0, 9.007e15);
            if (x != std::round(x)) n[k].fail("expected a whole number");
            *v = static_cast<std::uint64_t>(x);
          },
          [v] { return std::to_string(*v); }};
}

ConfigField flag(std::string key, bool* v, std::string help) {
  return {std::move(key), std::move(help),
          [v](const core::ConfigNode& n, const std::string& k) {
            if (!n.has(k)) n[k].fail("missing");
            const std::string s = n.string(k);
            if (s != "true" && s != "false") n[k].fail("expected true or false");
            *v = s == "true";
          },
          [v] { return std::string(*v ? "true" : "false"); }};
}

ConfigField text(std::string key, std::string* v, std::vector<std::string> allowed,
                 std::string help) {
  return {std::move(key), std::move(help),
          [v, allowed](const core::ConfigNode& n, const std::string& k) {
            const std::string s = n.string(k);
            if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
              std::string list;
              for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
              n[k].fail("must be one of " + list);
            }
            *v = s;
          },
          [v] { return *v; }};
}

template <class Enum>
ConfigField choice(std::string key, Enum* v, std::vector<std::pair<std::string, Enum>> names,
                   std::string help) {
  return {std::move(key), std::move(help),
          [v, names](const core::ConfigNode& n, const std::string& k) {
            const std::string s = n.string(k);
            std::string list;
            for (const auto& [name, value] : names) {
              if (s == name) {
                *v = value;
                return;
              }
              list += (list.empty() ? "" : ", ") + name;
            }
            n[k].fail("must be one of " + list);
          },
          [v, names] {
            for (const auto& [name, value] : names) {
              if (value == *v) return name;
            }
            return std::string("?");
          }};
}

template <class Vector>
ConfigField vector(std::string key, Vector* v, std::string help) {
  return {std::move(key), std::move(help),
          [v](const core::ConfigNode& n, const std::string& k) {
            *v = n.vector(k, static_cast<std::size_t>(v->size()));
          },
          [v] {
            std::string s = "[";
            for (Eigen::Index i = 0; i < v->size(); ++i) s += (i ? ", " : "") + number_text((*v)(i));
            return s + "]";
          }};
}

// Splits "a.b" into ("a", "b"); "a" into ("", "a").
std::pair<std::string, std::string> split_key(const std::string& key) {
  const auto dot = key.find('.');
  if (dot == std::string::npos) return {"", key};
  return {key.substr(0, dot), key.substr(dot + 1)};
}

}  // namespace

bool NetworkSettings::loss_on(int id) const {
  if (loss_agents == "all") return true;
  std::stringstream ids(loss_agents);
  for (std::string s; std::getline(ids, s, ',');) {
    if (std::atoi(s.c_str()) == id) return true;
  }
  return false;
}

std::mt19937_64 random_stream(std::uint64_t seed, std::uint64_t plane, Purpose purpose) {
  const auto p = static_cast<std::uint64_t>(purpose);
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(plane), static_cast<std::uint32_t>(p)};
  return std::mt19937_64(seq);
}

SwarmConfig SwarmConfig::defaults(const std::string& aircraft_file) {
  SwarmConfig c;
  c.aircraft_file = aircraft_file;
  const core::AircraftParameters p = core::load_aircraft(aircraft_file);
  c.agent.planner = core::PlannerSettings::defaults(p);
  // Virtual time and lockstep: the budget is the iteration limit; a CPU-time stop would make runs
  // depend on the machine's load. Real time adds its deadline per interval.
  c.agent.planner.cpu_time_budget = 1e4;
  c.agent.planner.wall_time_budget = 0.0;
  // Plan centres 0.9 m apart: the airframe boxes (0.60 long, 0.61 span) touch up to 0.87 m apart
  // centre to centre (docs/controller.md).
  c.agent.planner.separation = 0.9;
  // Plans at least two intervals T long (N h_min = 0.4 s): a shorter one leaves nothing to fly
  // when the next solve fails, and with the elastic final box a solve can otherwise shrink h until
  // every knot sits by the start, every row met, and pay the penalty for the goal it gave up.
  c.agent.planner.h_min = 2.0 * c.agent.controller.replan_interval / c.agent.planner.intervals;
  c.geofence.constrain(&c.agent.planner, c.geofence_inset);
  return c;
}

void SwarmConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("swarm config: " + what); };
  if (scenario.name != "box" && scenario.name != "search") fail("scenario.name must be box or search");
  if (scenario.planes < 1 || scenario.planes > 16) fail("scenario.planes must be in [1, 16]");
  if (!(scenario.duration > 0.0)) fail("scenario.duration must be > 0");
  if (!(world.physics_step > 0.0)) fail("world.physics_step must be > 0");
  const auto whole = [&](double period, const char* what) {
    const double r = period / world.physics_step;
    if (std::abs(r - std::round(r)) > 1e-6 || std::round(r) < 1) {
      fail(std::string(what) + " must be a whole number of physics steps");
    }
  };
  whole(1.0 / world.mocap_rate, "the mocap period");
  whole(agent.controller.control_period, "controller.control_period");
  if (std::round(agent.controller.control_period * world.mocap_rate) < 1) {
    fail("controller.control_period must be at least one mocap period");
  }
  if (!(messages.loss >= 0.0 && messages.loss <= 1.0)) fail("messages.loss must be in [0, 1]");
  if (!(messages.delay >= world.physics_step)) fail("messages.delay must be at least one physics step");
  if (!(messages.jitter >= 0.0) || !(messages.reorder >= 0.0 && messages.reorder <= 1.0) ||
      !(messages.reorder_hold >= 0.0)) {
    fail("messages.jitter and reorder_hold must be >= 0, reorder in [0, 1]");
  }
  const NetworkSettings& n = network;
  for (double l : {n.loss_plan, n.loss_state, n.loss_command}) {
    if (!(l >= 0.0 && l <= 1.0)) fail("network.loss_plan, loss_state and loss_command must be in [0, 1]");
  }
  if (n.loss_direction != "in" && n.loss_direction != "out" && n.loss_direction != "both") {
    fail("network.loss_direction must be in, out or both, not " + n.loss_direction);
  }
  if (n.loss_agents != "all") {
    std::stringstream ids(n.loss_agents);
    for (std::string id; std::getline(ids, id, ',');) {
      char* end = nullptr;
      const long v = std::strtol(id.c_str(), &end, 10);
      if (id.empty() || *end != '\0' || v < 1 || v > scenario.planes) {
        fail("network.loss_agents must be all or plane ids 1.." + std::to_string(scenario.planes) +
             " separated by commas, not '" + n.loss_agents + "'");
      }
    }
  }
  if (!(n.receive.delay >= 0.0) || !(n.receive.jitter >= 0.0) ||
      !(n.receive.reorder >= 0.0 && n.receive.reorder <= 1.0) || !(n.receive.reorder_hold >= 0.0)) {
    fail("network.delay, jitter and reorder_hold must be >= 0, reorder in [0, 1]");
  }
  if (n.cut_agent < 0 || n.cut_agent > scenario.planes) {
    fail("network.cut_agent must be 0 (none) or a plane id 1.." + std::to_string(scenario.planes));
  }
  if (!(n.cut_start >= 0.0) || !(n.cut_seconds >= 0.0)) {
    fail("network.cut_start and cut_seconds must be >= 0");
  }
  if (replan_phases < 0) fail("replan_phases must be >= 0");
  if (!(goal_clearance_margin >= 0.0)) fail("goal_clearance_margin must be >= 0");
  if (world.position_noise < 0 || world.attitude_noise < 0 || world.model_error < 0 ||
      world.model_error >= 0.5 || world.gust_sigma < 0 || !(world.gust_time_constant > 0)) {
    fail("world noise, gust and model-error settings must be >= 0 (model_error < 0.5)");
  }
  agent.validate();
  geofence.validate();
}

std::vector<ConfigField> config_fields(SwarmConfig& c) {
  core::RecedingHorizonSettings& r = c.agent.controller;
  core::PlannerSettings& p = c.agent.planner;
  WorldSettings& w = c.world;
  MessageSettings& m = c.messages;
  return {
      text("aircraft_file", &c.aircraft_file, {}, "aircraft YAML file"),
      count("seed", &c.seed, "seed of every random draw"),
      text("scenario.name", &c.scenario.name, {"box", "search"}, "pattern: box or search"),
      integer("scenario.planes", &c.scenario.planes, 1, 16, "number of planes"),
      number("scenario.duration", &c.scenario.duration, 0.1, 1e6, "flight time [s]"),
      number("scenario.altitude", &c.scenario.altitude, 0.0, 100.0, "plane 1's pattern altitude [m]"),
      number("scenario.altitude_step", &c.scenario.altitude_step, -10.0, 10.0,
             "each next plane's pattern this much higher [m]"),
      number("scenario.corner_radius", &c.scenario.corner_radius, 0.0, 2.0, "box corners [m]"),
      number("world.physics_step", &w.physics_step, 1e-4, 0.1, "RK4 step of the truth [s]"),
      number("world.mocap_rate", &w.mocap_rate, 1.0, 1000.0, "pose samples per second [Hz]"),
      number("world.position_noise", &w.position_noise, 0.0, 0.1, "mocap sigma per axis [m]"),
      number("world.attitude_noise", &w.attitude_noise, 0.0, 0.2, "mocap sigma per axis [rad]"),
      number("world.model_error", &w.model_error, 0.0, 0.49, "truth parameters scaled by 1 + U(-e, e)"),
      number("world.gust_sigma", &w.gust_sigma, 0.0, 5.0, "wind sigma per axis [m/s]"),
      number("world.gust_time_constant", &w.gust_time_constant, 1e-3, 1e3, "[s]"),
      number("world.launch_position_noise", &w.launch_position_noise, 0.0, 1.0, "[m]"),
      number("world.launch_speed_noise", &w.launch_speed_noise, 0.0, 2.0, "[m/s]"),
      number("world.launch_attitude_noise", &w.launch_attitude_noise, 0.0, 0.5, "[rad]"),
      number("world.launch_lead", &w.launch_lead, 0.0, 5.0, "throws start this far before activation [m]"),
      number("messages.loss", &m.loss, 0.0, 1.0, "probability a peer misses a plan (one process)"),
      number("messages.delay", &m.delay, 1e-4, 5.0, "plan transport delay (one process) [s]"),
      number("messages.jitter", &m.jitter, 0.0, 5.0, "extra delay, uniform in [0, jitter] [s]"),
      number("messages.reorder", &m.reorder, 0.0, 1.0, "probability a plan is held back"),
      number("messages.reorder_hold", &m.reorder_hold, 0.0, 5.0, "[s]"),
      number("network.loss_plan", &c.network.loss_plan, 0.0, 1.0,
             "distributed: peers' plan datagrams dropped on the selected hosts [-]"),
      number("network.loss_state", &c.network.loss_state, 0.0, 1.0,
             "distributed: the world's state datagrams to an agent dropped [-]"),
      number("network.loss_command", &c.network.loss_command, 0.0, 1.0,
             "distributed: an agent's command and status datagrams to the world dropped [-]"),
      text("network.loss_direction", &c.network.loss_direction, {"in", "out", "both"},
           "plan loss on receipt, on sending, or both"),
      text("network.loss_agents", &c.network.loss_agents, {}, "all, or the ids given the loss (1,3)"),
      number("network.delay", &c.network.receive.delay, 0.0, 5.0,
             "distributed: added to each peer plan's arrival [s]"),
      number("network.jitter", &c.network.receive.jitter, 0.0, 5.0,
             "distributed: more, uniform in [0, jitter] [s]"),
      number("network.reorder", &c.network.receive.reorder, 0.0, 1.0,
             "distributed: probability a plan is held back by reorder_hold"),
      number("network.reorder_hold", &c.network.receive.reorder_hold, 0.0, 5.0, "[s]"),
      integer("network.cut_agent", &c.network.cut_agent, 0, 16, "this agent's link goes down; 0: none"),
      number("network.cut_start", &c.network.cut_start, 0.0, 1e6, "[s] after the flight starts"),
      number("network.cut_seconds", &c.network.cut_seconds, 0.0, 1e6, "[s]"),
      number("controller.replan_interval", &r.replan_interval, 0.02, 5.0, "T [s]"),
      number("controller.control_period", &r.control_period, 1e-3, 1.0, "tracking period [s]"),
      number("controller.prediction_step", &r.prediction_step, 1e-4, 1.0, "x_hat_0 RK4 step [s]"),
      number("controller.tube_radius", &r.tube_radius, 0.0, 10.0,
             "rho: the tube assumed, the measured tube's floor [m]"),
      flag("controller.tube_online", &r.tube.enabled,
           "measure the tube from own tracking (false: rho always)"),
      count("controller.tube_window", &r.tube.window, "plans in the tube's sliding window"),
      count("controller.tube_min_samples", &r.tube.min_samples, "below this many: rho"),
      number("controller.tube_delta", &r.tube.delta, 1e-6, 0.5, "1 - confidence of the bound"),
      number("controller.tube_violation_rate", &r.tube.violation_rate, 1e-3, 0.99,
             "bound on P(a plan's path leaves its tube)"),
      number("controller.tube_max", &r.tube.max_radius, 0.0, 10.0, "largest tube [m]"),
      number("controller.tube_epsilon", &r.tube_epsilon, 0.0, 10.0,
             "epsilon: second window (T, 2T] held against rho + epsilon [m]"),
      number("controller.failsafe_coast", &r.failsafe_coast, 0.0, 10.0,
             "no state: plan flown on, dead-reckoned, this long; then the glide [s]"),
      number("controller.cruise_speed", &r.cruise_speed, 1.0, 20.0, "[m/s]"),
      number("controller.horizon", &r.horizon, 0.1, 10.0, "goal look-ahead [s]"),
      vector("controller.tvlqr_q", &r.weights.q, "TVLQR state weights"),
      vector("controller.tvlqr_r", &r.weights.r, "TVLQR input weights"),
      vector("controller.tvlqr_q_final", &r.weights.q_final, "TVLQR terminal weights"),
      number("controller.safe_z_min", &r.safe_z_min, -100.0, 100.0, "fallback band [m]"),
      number("controller.safe_z_max", &r.safe_z_max, -100.0, 100.0, "fallback band [m]"),
      number("controller.fallback_altitude_error_limit", &r.fallback_altitude_error_limit, 0.0,
             10.0, "[m]"),
      number("controller.fallback_return_lookahead", &r.fallback_return_lookahead, 0.0, 10.0,
             "the fallback turns back when this far ahead leaves its rectangle [s]"),
      number("controller.goal_clearance", &r.goal_clearance, 0.0, 10.0, "0: no goal deconfliction [m]"),
      number("controller.goal_clearance_window", &r.goal_clearance_window, 0.0, 10.0, "[s]"),
      number("controller.goal_lateral_step", &r.goal_lateral_step, 0.0, 10.0, "[m]"),
      number("controller.goal_vertical_step", &r.goal_vertical_step, 0.0, 10.0, "[m]"),
      integer("planner.intervals", &p.intervals, 1, static_cast<int>(core::kMaxPlanKnots) - 1, "N"),
      number("planner.h_min", &p.h_min, 1e-5, 1.0, "[s]"),
      number("planner.h_max", &p.h_max, 1e-5, 1.0, "[s]"),
      vector("planner.q", &p.q, "running state weights"),
      vector("planner.r", &p.r, "running input weights"),
      vector("planner.q_final", &p.q_final, "terminal weights"),
      vector("planner.initial_box", &p.initial_box, "|x_0 - x_start| bounds"),
      vector("planner.final_box", &p.final_box, "|x_N - x_goal| bounds"),
      vector("planner.x_min", &p.x_min, "state bounds"),
      vector("planner.x_max", &p.x_max, "state bounds"),
      vector("planner.u_min", &p.u_min, "input bounds"),
      vector("planner.u_max", &p.u_max, "input bounds"),
      number("planner.separation", &p.separation, 0.0, 100.0, "d between plan centres [m]"),
      number("planner.final_box_penalty", &p.final_box_penalty, 0.0, 1e9,
             "elastic final box: cost per m or rad outside it; 0: hard bounds"),
      number("planner.position_bound_penalty", &p.position_bound_penalty, 0.0, 1e9,
             "elastic position bounds near the start: cost per m outside; 0: hard"),
      number("planner.elastic_bound_margin", &p.elastic_bound_margin, 0.0, 1e3,
             "a start this close to a position bound makes that bound elastic [m]"),
      number("planner.separation_recovery_acceleration", &p.separation_recovery_acceleration, 0.0,
             100.0, "[m/s^2]"),
      choice("planner.pairing", &p.pairing,
             {{"interpolated", core::CollisionPairing::kInterpolated},
              {"window", core::CollisionPairing::kWindow}},
             "collision pairing"),
      choice("planner.linear_solver", &p.linear_solver,
             {{"structured", core::LinearSolver::kStructured}, {"mumps", core::LinearSolver::kMumps}},
             "KKT factorization"),
      integer("planner.max_iterations", &p.max_iterations, 1, 100000, "per attempt"),
      number("planner.cpu_time_budget", &p.cpu_time_budget, 1e-3, 1e6, "Ipopt max_cpu_time [s]"),
      number("planner.tolerance", &p.tolerance, 1e-12, 1.0, "Ipopt tol"),
      number("planner.acceptable_tolerance", &p.acceptable_tolerance, 1e-12, 1.0, "Ipopt acceptable_tol"),
      vector("geofence.center", &c.geofence.center, "[m]"),
      number("geofence.size_x", &c.geofence.size_x, 0.0, 1e4, "[m]"),
      number("geofence.size_y", &c.geofence.size_y, 0.0, 1e4, "[m]"),
      number("geofence.z_min", &c.geofence.z_min, -1e4, 1e4, "[m]"),
      number("geofence.z_max", &c.geofence.z_max, -1e4, 1e4, "[m]"),
      number("geofence.inset", &c.geofence_inset, 0.0, 10.0, "planner bounds this far inside [m]"),
      number("tracking_threshold", &c.tracking_threshold, 0.0, 10.0, "rho of the statistic [m]"),
      flag("retry_cold", &c.agent.retry_cold, "cold retry after the retry at retry_separation"),
      flag("attempts_side_by_side", &c.agent.attempts_side_by_side,
           "the retry at retry_separation beside the warm attempt (same flight)"),
      number("retry_separation", &c.agent.retry_separation, 0.0, 5.0, "0: none [m]"),
      number("retry_goal_box", &c.agent.retry_goal_box, 0.0, 5.0, "[m]"),
      integer("warm_stall_iterations", &c.agent.warm_stall_iterations, 0, 100000, "0: none"),
      number("stall_fraction", &c.agent.stall_fraction, 1e-6, 1.0, "(0, 1]"),
      flag("republish_on_failure", &c.agent.republish_on_failure, "send the current plan again"),
      number("goal_clearance_margin", &c.goal_clearance_margin, 0.0, 10.0, "[m]"),
      integer("replan_phases", &c.replan_phases, 0, 16, "0: one per plane"),
      flag("fallback_to_pattern_altitude", &c.fallback_to_pattern_altitude, ""),
      number("fallback_return_margin", &c.fallback_return_margin, 0.0, 100.0, "[m]"),
      integer("plan_copies", &c.plan_copies, 1, 4,
              "distributed, real time: each plan sent this many times, a control cycle apart"),
  };
}

SwarmConfig load_swarm_config(const std::string& path) {
  const core::ConfigNode root = core::ConfigNode::load_file(path);
  std::string aircraft = core::default_aircraft_file();
  if (root.has("aircraft_file")) aircraft = root.string("aircraft_file");
  SwarmConfig c;
  try {
    c = SwarmConfig::defaults(aircraft);
  } catch (const std::exception& e) {
    root["aircraft_file"].fail(e.what());
  }
  const bool bounds_given = root.has("planner") && root["planner"].has("x_min");
  std::map<std::string, std::vector<std::string>> groups;  // group -> names
  for (ConfigField& f : config_fields(c)) {
    const auto [group, name] = split_key(f.key);
    groups[group].push_back(name);
    if (group.empty()) {
      if (root.has(name)) f.read(root, name);
    } else if (root.has(group) && root[group].has(name)) {
      f.read(root[group], name);
    }
  }
  std::vector<std::string> top = groups[""];
  for (const auto& [group, names] : groups) {
    if (group.empty()) continue;
    top.push_back(group);
    if (root.has(group)) root[group].expect_only(names);
  }
  root.expect_only(top);
  if (!bounds_given) c.geofence.constrain(&c.agent.planner, c.geofence_inset);
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw core::ConfigError(path + ": " + e.what());
  }
  return c;
}

void set_field(SwarmConfig* c, const std::string& key_equals_value) {
  const auto eq = key_equals_value.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw core::ConfigError("--set " + key_equals_value + ": expected KEY=VALUE");
  }
  const std::string key = key_equals_value.substr(0, eq);
  const std::string value = key_equals_value.substr(eq + 1);
  const core::ConfigNode doc = core::ConfigNode::parse("v: " + value, "--set " + key);
  for (ConfigField& f : config_fields(*c)) {
    if (f.key == key) {
      f.read(doc, "v");
      return;
    }
  }
  throw core::ConfigError("--set: no setting named '" + key + "' (see config.yaml for the keys)");
}

std::string to_yaml(const SwarmConfig& c) {
  SwarmConfig copy = c;  // the table binds to a mutable config
  std::ostringstream o;
  std::string current_group;
  for (const ConfigField& f : config_fields(copy)) {
    const auto [group, name] = split_key(f.key);
    if (group != current_group) {
      if (!group.empty()) o << group << ":\n";
      current_group = group;
    }
    o << (group.empty() ? "" : "  ") << name << ": " << f.write();
    if (!f.help.empty()) o << "  # " << f.help;
    o << "\n";
  }
  return o.str();
}

namespace {

// Launch points of a box swarm of more than four planes, as arc lengths of the counter-clockwise
// loop (the layouts of two to four planes are fixed, in plane_setup). Candidates are the points of
// the straight edges every 0.1 m (a throw into a corner, near the fence, leaves no room to turn).
// Plane by plane, each takes the candidate that is (1) at least `close` from every plane placed
// where they are thrown, `lead` before their launch points (horizontally along the loop, with the
// height difference; those flying its way keep that
// spacing for the whole flight), or the one that falls least short, then (2) met latest by a
// plane flying the other way within close/2 of its altitude (an encounter that needs a large
// climb or dive), then (3) latest by one within `close`; ties go to the first candidate. Two
// planes flying opposite ways at v meet when their gap along the loop has closed at 2 v.
std::vector<double> box_launch_arcs(const core::BoxPattern& loop, const std::vector<double>& altitude,
                                    const std::vector<bool>& clockwise, double speed, double close,
                                    double lead) {
  const double perimeter = loop.perimeter();
  std::vector<double> candidates;
  for (double s = 0.0; s < perimeter; s += 0.1) {
    Eigen::Vector3d p;
    double yaw = 0.0, k_before = 0.0, k_at = 0.0, k_after = 0.0;
    loop.at(s - 0.1, &p, &yaw, &k_before);
    loop.at(s, &p, &yaw, &k_at);
    loop.at(s + 0.1, &p, &yaw, &k_after);
    if (k_before == 0.0 && k_at == 0.0 && k_after == 0.0) candidates.push_back(s);
  }
  const auto along = [&](double a, double b) {  // a ahead of b along the loop [m], in [0, P)
    const double d = std::fmod(a - b, perimeter);
    return d < 0.0 ? d + perimeter : d;
  };
  // Where each is thrown: `lead` before its launch point, along its own direction.
  const auto thrown = [&](double s, bool cw) { return cw ? s + lead : s - lead; };
  std::vector<double> arcs, throws;
  for (std::size_t i = 0; i < altitude.size(); ++i) {
    double best_s = candidates.front();
    std::array<double, 3> best_key{-1e9, -1e9, -1e9};
    for (double launch : candidates) {
      const double s = thrown(launch, clockwise[i]);
      double spacing = 0.0, hard = 1e9, soft = 1e9;  // spacing: the worst shortfall, <= 0
      for (std::size_t j = 0; j < arcs.size(); ++j) {
        const double dz = std::abs(altitude[i] - altitude[j]);
        if (dz >= close) continue;
        const double needed = std::sqrt(close * close - dz * dz);
        spacing = std::min(spacing, std::min(along(s, throws[j]), along(throws[j], s)) - needed);
        if (clockwise[i] != clockwise[j]) {
          // The counter-clockwise plane moves to larger arcs; they meet when it has closed the
          // gap to the clockwise one.
          const double gap = clockwise[i] ? along(s, throws[j]) : along(throws[j], s);
          const double meet = gap / (2.0 * speed);
          soft = std::min(soft, meet);
          if (dz < 0.5 * close) hard = std::min(hard, meet);
        }
      }
      const std::array<double, 3> key{spacing, hard, soft};
      if (key > best_key) {
        best_key = key;
        best_s = launch;
      }
    }
    arcs.push_back(best_s);
    throws.push_back(thrown(best_s, clockwise[i]));
  }
  return arcs;
}

}  // namespace

PlaneSetup plane_setup(const SwarmConfig& c, const core::FlightModel& nominal, int i) {
  const int n = c.scenario.planes;
  const double big_t = c.agent.controller.replan_interval;
  const double period = c.agent.controller.control_period;
  const core::TrimResult trim = core::trim_level_flight(nominal, c.agent.controller.cruise_speed);
  if (!trim.converged) throw std::invalid_argument("no level trim at the cruise speed");
  core::GoalShape shape;
  shape.trim = trim.x;
  shape.speed = c.agent.controller.cruise_speed;
  shape.lookahead = c.agent.controller.horizon;
  shape.gravity = nominal.parameters().gravity;

  PlaneSetup s;
  s.id = static_cast<core::AgentId>(i + 1);
  s.altitude = c.scenario.altitude + c.scenario.altitude_step * i;
  if (c.scenario.name == "box") {
    core::BoxPatternSettings b;
    b.altitude = s.altitude;
    b.clockwise = (i % 2) == 1;
    b.corner_radius = c.scenario.corner_radius;
    s.pattern = std::make_unique<core::BoxPattern>(b, shape);
  } else {
    core::SearchPatternSettings sp;
    sp.altitude = s.altitude;
    sp.seed = random_stream(c.seed, static_cast<std::uint64_t>(i), Purpose::kSearch)();
    s.pattern = std::make_unique<core::SearchPattern>(sp, shape);
  }
  // Box: each plane thrown along the middle of a different edge of its own pattern (a throw into
  // a corner, close to the fence, leaves no room to turn). Search: spread on a circle.
  double fraction = static_cast<double>(i) / n;
  if (const auto* b = dynamic_cast<const core::BoxPattern*>(s.pattern.get())) {
    fraction = b->edge_middle(i) / b->perimeter();
    // Alternating boxes of 2-4 planes: launched at edge middles (in counter-clockwise loop terms:
    // 0 bottom, 1 right, 2 top, 3 left) chosen so that clockwise/counter-clockwise pairs first
    // meet after about 1.15-1.7 s, one pair of the 4-plane layout at 0.6 s (docs/controller.md).
    // More planes: straight-edge points chosen plane by plane (box_launch_arcs).
    static constexpr int kEdges[3][4] = {{0, 2, 0, 0}, {0, 2, 3, 0}, {0, 2, 3, 1}};
    if (n >= 2) {
      double s_ccw = 0.0;
      if (n <= 4) {
        s_ccw = b->edge_middle(kEdges[n - 2][i]);
      } else {
        core::BoxPatternSettings loop_settings;
        loop_settings.corner_radius = c.scenario.corner_radius;
        const core::BoxPattern loop(loop_settings, shape);
        std::vector<double> altitude;
        std::vector<bool> clockwise;
        for (int j = 0; j <= i; ++j) {
          altitude.push_back(c.scenario.altitude + c.scenario.altitude_step * j);
          clockwise.push_back(j % 2 == 1);
        }
        s_ccw = box_launch_arcs(loop, altitude, clockwise, c.agent.controller.cruise_speed,
                                c.agent.planner.separation + 0.25, c.world.launch_lead).back();
      }
      // The clockwise pattern is the mirror image in y: its arc length s' reaches the
      // counter-clockwise loop's point s at s' = P/2 - s.
      const double s_own = (i % 2 == 1) ? 0.5 * b->perimeter() - s_ccw : s_ccw;
      fraction = std::fmod(s_own / b->perimeter() + 1.0, 1.0);
    }
  }
  s.pattern->launch_pose(fraction, &s.p_launch, &s.yaw);
  const Eigen::Vector3d heading(std::cos(s.yaw), std::sin(s.yaw), 0.0);

  s.settings = c.agent;
  core::RecedingHorizonSettings& cs = s.settings.controller;
  if (cs.goal_clearance > 0.0) {
    cs.goal_clearance =
        std::max(cs.goal_clearance, c.agent.planner.separation + c.goal_clearance_margin);
  }
  cs.return_center = c.geofence.center;
  cs.return_half_extent =
      Eigen::Vector2d(0.5 * c.geofence.size_x, 0.5 * c.geofence.size_y).array() -
      c.fallback_return_margin;
  // Goals inside the planner's position bounds (the geofence less its inset) and a little more.
  for (int a = 0; a < 3; ++a) {
    cs.goal_min(a) = c.agent.planner.x_min(core::ix::kPx + a) + 0.1;
    cs.goal_max(a) = c.agent.planner.x_max(core::ix::kPx + a) - 0.1;
  }
  const int groups = c.replan_phases == 0 ? n : c.replan_phases;
  const double phase = big_t * static_cast<double>(i % groups) / groups;
  cs.replan_phase = period * std::round(phase / period);
  if (c.fallback_to_pattern_altitude) cs.fallback_altitude = s.altitude;
  cs.activation_normal = heading;
  cs.activation_offset = heading.dot(s.p_launch);
  return s;
}

}  // namespace wingswarm::agent
