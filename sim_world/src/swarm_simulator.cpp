#include "swarm_simulator.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include <time.h>

#include "run_folder.hpp"
#include "wingswarm/core/airframe_contact.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/metrics.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::sim {
namespace {

using core::ix::kPx;
using core::StateVector;
using core::InputVector;

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double process_cpu_seconds() {
  timespec t{};
  if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t) != 0) return 0.0;
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// One random stream per (seed, plane, purpose), so that changing one plane or one noise source
// leaves the others' draws alone.
std::mt19937_64 stream(std::uint64_t seed, std::uint64_t plane, std::uint64_t purpose) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(plane), static_cast<std::uint32_t>(purpose)};
  return std::mt19937_64(seq);
}

enum Purpose : std::uint64_t { kModel = 1, kLaunch, kMocap, kWind, kMessages, kSearch };

// Scales the truth's parameters by 1 + U(-e, e) each: mass, inertia, every plate's area, thrust.
core::AircraftParameters perturbed(core::AircraftParameters p, double e, std::mt19937_64& rng) {
  if (e <= 0.0) return p;
  std::uniform_real_distribution<double> u(-e, e);
  p.mass *= 1.0 + u(rng);
  for (int i = 0; i < 3; ++i) p.inertia(i, i) *= 1.0 + u(rng);
  // A rigid body's principal moments obey J_i <= J_j + J_k; the Edge's J_zz is within 3 % of
  // J_xx + J_yy, so independent scaling can break it. Pull the largest back inside.
  for (int i = 0; i < 3; ++i) {
    const double others = p.inertia((i + 1) % 3, (i + 1) % 3) + p.inertia((i + 2) % 3, (i + 2) % 3);
    p.inertia(i, i) = std::min(p.inertia(i, i), 0.999 * others);
  }
  for (core::Surface& s : p.surfaces) s.area_factor *= 1.0 + u(rng);
  p.thrust_b *= 1.0 + u(rng);
  return p;
}

// Truth dynamics with wind w(t) (W frame): the state's velocity is air-relative, v_a = v_B -
// R' w, for which the flight model's f is exact; the position moves with the air, and a changing
// wind appears as -R' w' in v_a'.
StateVector world_rate(const core::FlightModel& model, const StateVector& x, const InputVector& u,
                       const Eigen::Vector3d& wind, const Eigen::Vector3d& wind_rate) {
  StateVector d = model.f(x, u);
  d.segment<3>(kPx) += wind;
  const Eigen::Matrix3d r_WB = core::rotation_matrix(x.segment<3>(core::ix::kRoll));
  d.segment<3>(core::ix::kVx) -= r_WB.transpose() * wind_rate;
  return d;
}

// Mocap-like measurement: noisy pose at the frame rate, velocities by differencing poses over one
// frame (as the paper's pipeline did).
struct Mocap {
  bool has_previous = false;
  Eigen::Vector3d p_prev = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r_prev = Eigen::Matrix3d::Identity();
  core::MeasuredState last;
  std::uint64_t frames = 0;
};

struct PendingMessage {
  core::AgentId to = 0;
  core::SharedPlan plan;
};

// The outcome of an interval's retry at retry_separation, for the cold retry's gate
// (SimConfig::cold_gate_iterations): set once on the simulation thread, waited for on the cold
// retry's. The gate's answer depends only on that outcome, never on when it is asked.
class RelaxedOutcome {
 public:
  void set(bool usable) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      state_ = usable ? kUsable : kNone;
    }
    changed_.notify_all();
  }
  /// Whether the cold retry goes on past its gate: only if the retry found no plan. Waits for
  /// the outcome, or until *cancel is set (then false: the attempt is no longer needed).
  bool cold_goes_on(const std::atomic<bool>* cancel) {
    std::unique_lock<std::mutex> lock(mutex_);
    while (state_ == kUnknown) {
      if (cancel != nullptr && cancel->load()) return false;
      changed_.wait_for(lock, std::chrono::milliseconds(1));  // polls the cancel flag
    }
    return state_ == kNone;
  }

 private:
  enum State { kUnknown, kUsable, kNone };
  std::mutex mutex_;
  std::condition_variable changed_;
  State state_ = kUnknown;
};

// One planning attempt on a thread of its own (SimConfig::parallel_attempts). It solves a copy
// of the problem, with copies of the peers' plans and of the guess it points to, so that the
// simulation may go on while an attempt whose result is no longer needed winds down.
class AttemptThread {
 public:
  AttemptThread() = default;
  AttemptThread(const AttemptThread&) = delete;
  AttemptThread& operator=(const AttemptThread&) = delete;
  ~AttemptThread() {
    cancel();
    join();
  }

  /// Starts optimizer->solve(problem); waits for the previous attempt first.
  void start(core::TrajectoryOptimizer* optimizer, const core::PlanningProblem& problem) {
    join();
    cancel_.store(false);
    usable_.store(false);
    done_.store(false);
    also_.store(nullptr);
    problem_ = problem;
    obstacles_.reset();
    guess_.reset();
    if (problem.obstacles != nullptr) {
      obstacles_.emplace(*problem.obstacles);
      problem_.obstacles = &*obstacles_;
    }
    if (problem.initial_guess != nullptr) {
      guess_.emplace(*problem.initial_guess);
      problem_.initial_guess = &*guess_;
    }
    problem_.cancel = &cancel_;
    thread_ = std::thread([this, optimizer] {
      try {
        result_ = optimizer->solve(problem_);
      } catch (const std::exception& e) {
        result_ = core::PlanResult{};
        result_.message = std::string("the attempt threw: ") + e.what();
      }
      if (result_.usable()) {
        usable_.store(true);
        if (std::atomic<bool>* also = also_.load()) also->store(true);
      }
      done_.store(true);
    });
  }
  /// Asks the running attempt to stop at its next iteration.
  void cancel() { cancel_.store(true); }
  /// Set once the attempt has ended with a usable plan (for another attempt's PlanningProblem::cancel).
  const std::atomic<bool>* usable_flag() const { return &usable_; }
  /// Whether the last attempt has ended (true before the first).
  bool done() const { return done_.load(); }
  /// Sets *flag too once the attempt has a usable plan (now, if it has one already); null: not.
  void signal_when_usable(std::atomic<bool>* flag) {
    also_.store(flag);
    if (flag != nullptr && usable_.load()) flag->store(true);
  }
  /// Waits for the attempt and hands over its result.
  core::PlanResult result() {
    join();
    return std::move(result_);
  }

 private:
  void join() {
    if (thread_.joinable()) thread_.join();
  }
  std::thread thread_;
  std::atomic<bool> cancel_{false}, usable_{false}, done_{true};
  std::atomic<std::atomic<bool>*> also_{nullptr};
  core::PlanningProblem problem_;
  std::optional<core::TrajectoryObstacleMap> obstacles_;
  std::optional<core::HermiteTrajectory> guess_;
  core::PlanResult result_;
};

// Whether the attempts of an interval run side by side (SimConfig::parallel_attempts): only with
// a cold retry to start beside the warm attempt, and not with MUMPS, which is not reentrant.
bool attempts_side_by_side(const SimConfig& c) {
  return c.parallel_attempts && c.retry_cold &&
         c.planner.linear_solver == core::LinearSolver::kStructured;
}

// A plane's state in one world: everything a speculative branch copies (Flight::resolve).
struct Plane {
  core::AgentId id = 0;
  StateVector x;  // truth, air-relative velocity
  InputVector u_world = InputVector::Zero();  // servo rates and throttle held this cycle
  Eigen::Vector3d wind = Eigen::Vector3d::Zero();
  std::mt19937_64 mocap_rng, wind_rng;
  Mocap mocap;
  std::optional<core::RecedingHorizonController> controller;
  std::optional<core::GeofenceMonitor> fence;
  PlaneSummary summary;
  double tracking_error_sum = 0.0;
  double solve_wall_sum = 0.0;
  double iterations_sum = 0.0;
  core::CommandMode last_mode = core::CommandMode::kPassive;
  std::uint64_t last_altitude_violations = 0;
  std::uint64_t last_geofence_violations = 0;
  Eigen::Vector3d ground_velocity() const {
    return core::rotation_matrix(x.segment<3>(core::ix::kRoll)) * x.segment<3>(core::ix::kVx) +
           wind;
  }
};

// What every world's copy of a plane shares: its truth airframe (fixed) and its optimizers, whose
// only state between solves is the multipliers left for the next warm start
// (TrajectoryOptimizer: a solve depends on the problem, the settings and those multipliers).
struct PlaneSolvers {
  std::unique_ptr<core::FlightModel> truth_model;
  std::unique_ptr<core::TrajectoryOptimizer> optimizer;
  std::unique_ptr<core::TrajectoryOptimizer> retry_optimizer;  // at retry_separation, or null
  // SimConfig::parallel_attempts: the cold retry's optimizer (the planner's settings) and its
  // thread, declared after it so that the thread is joined before the optimizer goes.
  std::unique_ptr<core::TrajectoryOptimizer> cold_optimizer;
  // With the cold retry's gate, the retry at retry_separation runs beside the warm attempt
  // instead, on the same thread, with this optimizer of its own (retry_optimizer's settings).
  std::unique_ptr<core::TrajectoryOptimizer> relaxed_optimizer;
  std::unique_ptr<AttemptThread> cold_attempt;
};

std::vector<std::string> state_columns(const std::string& prefix) {
  return {prefix + "x", prefix + "y", prefix + "z", prefix + "roll", prefix + "pitch",
          prefix + "yaw", prefix + "aileron", prefix + "elevator", prefix + "rudder",
          prefix + "thrust", prefix + "vx_B", prefix + "vy_B", prefix + "vz_B", prefix + "wx_B",
          prefix + "wy_B", prefix + "wz_B"};
}

void append(std::vector<double>* row, const StateVector& x) {
  for (int i = 0; i < core::kNx; ++i) row->push_back(x(i));
}

}  // namespace

const char* to_string(Speculation s) {
  switch (s) {
    case Speculation::kOff: return "off";
    case Speculation::kOn: return "on";
    case Speculation::kAlways: return "always";
  }
  return "?";
}

Speculation parse_speculation(const std::string& text) {
  for (Speculation s : {Speculation::kOff, Speculation::kOn, Speculation::kAlways}) {
    if (text == to_string(s)) return s;
  }
  throw std::invalid_argument("speculation must be off, on or always, not '" + text + "'");
}

SimConfig SimConfig::defaults(const std::string& aircraft_file) {
  SimConfig c;
  c.aircraft_file = aircraft_file;
  const core::AircraftParameters p = core::load_aircraft(aircraft_file);
  c.planner = core::PlannerSettings::defaults(p);
  // Virtual time: the budget is the iteration limit; a CPU-time stop would make runs depend on
  // the machine's load.
  c.planner.cpu_time_budget = 1e4;
  c.planner.wall_time_budget = 0.0;
  // Plan centres 0.9 m apart (the planner's default is 0.7 m): the airframe boxes (0.60 long,
  // 0.61 span) touch up to 0.87 m apart centre to centre, and with 0.7 m the 3-plane boxes
  // collided while both planes tracked plans that kept 0.78-0.86 m (docs/controller.md).
  c.planner.separation = 0.9;
  c.geofence.constrain(&c.planner, c.geofence_inset);
  return c;
}

void SimConfig::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("sim config: " + what); };
  if (scenario.name != "box" && scenario.name != "search") fail("scenario must be box or search");
  if (scenario.planes < 1 || scenario.planes > 16) fail("planes must be in [1, 16]");
  if (!(scenario.duration > 0.0)) fail("duration must be > 0");
  if (!(world.physics_step > 0.0)) fail("physics_step must be > 0");
  const auto whole = [&](double period, const char* what) {
    const double r = period / world.physics_step;
    if (std::abs(r - std::round(r)) > 1e-6 || std::round(r) < 1) {
      fail(std::string(what) + " must be a whole number of physics steps");
    }
  };
  whole(1.0 / world.mocap_rate, "the mocap period");
  whole(controller.control_period, "control_period");
  if (std::round(controller.control_period * world.mocap_rate) < 1) {
    fail("control_period must be at least one mocap period");
  }
  if (!(messages.loss >= 0.0 && messages.loss <= 1.0)) fail("loss must be in [0, 1]");
  if (!(messages.delay >= world.physics_step)) fail("delay must be at least one physics step");
  if (!(messages.jitter >= 0.0) || !(messages.reorder >= 0.0 && messages.reorder <= 1.0) ||
      !(messages.reorder_hold >= 0.0)) {
    fail("jitter and reorder_hold must be >= 0, reorder in [0, 1]");
  }
  if (replan_phases < 0) fail("replan_phases must be >= 0");
  if (!(retry_separation >= 0.0) || !(goal_clearance_margin >= 0.0) || !(retry_goal_box >= 0.0)) {
    fail("retry_separation, retry_goal_box and goal_clearance_margin must be >= 0");
  }
  if (warm_stall_iterations < 0 || cold_stall_iterations < 0 ||
      !(stall_fraction > 0.0 && stall_fraction <= 1.0)) {
    fail("warm_ and cold_stall_iterations must be >= 0 and stall_fraction in (0, 1]");
  }
  if (cold_gate_iterations < 0) fail("cold_gate_iterations must be >= 0 (0: no gate)");
  if (warm_max_iterations < 0 || cold_max_iterations < 0 || relaxed_max_iterations < 0) {
    fail("warm_, cold_ and relaxed_max_iterations must be >= 0 (0: the planner's limit)");
  }
  if (world.position_noise < 0 || world.attitude_noise < 0 || world.model_error < 0 ||
      world.model_error >= 0.5 || world.gust_sigma < 0 || !(world.gust_time_constant > 0)) {
    fail("noise, gust and model-error settings must be >= 0 (model_error < 0.5)");
  }
  controller.validate();
  planner.validate();
  geofence.validate();
}

std::uint64_t SimResult::altitude_violations() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.altitude_violations;
  return n;
}
std::uint64_t SimResult::geofence_violations() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.geofence_violations;
  return n;
}
std::uint64_t SimResult::overruns() const {
  std::uint64_t n = 0;
  for (const PlaneSummary& p : planes) n += p.overruns;
  return n;
}
double SimResult::tracking_fraction() const {
  std::uint64_t n = 0, w = 0;
  for (const PlaneSummary& p : planes) {
    n += p.tracking_samples;
    w += p.tracking_within;
  }
  return n == 0 ? 0.0 : static_cast<double>(w) / n;
}

std::string to_yaml(const SimConfig& c) {
  std::ostringstream o;
  o.precision(10);
  auto vec = [&](const auto& v) {
    o << "[";
    for (int i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v(i);
    o << "]";
  };
  o << "aircraft_file: " << c.aircraft_file << "\nseed: " << c.seed << "\nscenario:\n  name: "
    << c.scenario.name << "\n  planes: " << c.scenario.planes
    << "\n  duration: " << c.scenario.duration << "  # [s]\n  altitude: " << c.scenario.altitude
    << "  # [m]\n  altitude_step: " << c.scenario.altitude_step
    << "  # [m]\n  corner_radius: " << c.scenario.corner_radius << "  # [m]\n";
  const WorldSettings& w = c.world;
  o << "world:\n  physics_step: " << w.physics_step << "  # [s]\n  mocap_rate: " << w.mocap_rate
    << "  # [Hz]\n  position_noise: " << w.position_noise
    << "  # [m]\n  attitude_noise: " << w.attitude_noise
    << "  # [rad]\n  model_error: " << w.model_error << "\n  gust_sigma: " << w.gust_sigma
    << "  # [m/s]\n  gust_time_constant: " << w.gust_time_constant
    << "  # [s]\n  launch_position_noise: " << w.launch_position_noise
    << "\n  launch_speed_noise: " << w.launch_speed_noise
    << "\n  launch_attitude_noise: " << w.launch_attitude_noise
    << "\n  launch_lead: " << w.launch_lead << "\n";
  o << "messages:\n  loss: " << c.messages.loss << "\n  delay: " << c.messages.delay
    << "  # [s]\n  jitter: " << c.messages.jitter << "  # [s]\n  reorder: " << c.messages.reorder
    << "\n  reorder_hold: " << c.messages.reorder_hold << "  # [s]\n";
  const core::RecedingHorizonSettings& r = c.controller;
  o << "controller:\n  replan_interval: " << r.replan_interval
    << "\n  control_period: " << r.control_period << "\n  prediction_step: " << r.prediction_step
    << "\n  tube_radius: " << r.tube_radius << "\n  cruise_speed: " << r.cruise_speed
    << "\n  horizon: " << r.horizon << "\n  tvlqr_q: ";
  vec(r.weights.q);
  o << "\n  tvlqr_r: ";
  vec(r.weights.r);
  o << "\n  tvlqr_q_final: ";
  vec(r.weights.q_final);
  o << "\n  safe_z_min: " << r.safe_z_min << "\n  safe_z_max: " << r.safe_z_max
    << "\n  fallback_altitude_error_limit: " << r.fallback_altitude_error_limit
    << "\n  goal_clearance: " << r.goal_clearance
    << "\n  goal_clearance_window: " << r.goal_clearance_window
    << "\n  goal_lateral_step: " << r.goal_lateral_step
    << "\n  goal_vertical_step: " << r.goal_vertical_step
    << "\n  guess_from_fallback: " << (r.guess_from_fallback ? "true" : "false") << "\n";
  o << "replan_phases: " << c.replan_phases << "  # 0: one per plane\nfallback_to_pattern_altitude: "
    << (c.fallback_to_pattern_altitude ? "true" : "false") << "\n";
  const core::PlannerSettings& p = c.planner;
  o << "planner:\n  intervals: " << p.intervals << "\n  h_min: " << p.h_min
    << "\n  h_max: " << p.h_max << "\n  q: ";
  vec(p.q);
  o << "\n  r: ";
  vec(p.r);
  o << "\n  q_final: ";
  vec(p.q_final);
  o << "\n  initial_box: ";
  vec(p.initial_box);
  o << "\n  final_box: ";
  vec(p.final_box);
  o << "\n  x_min: ";
  vec(p.x_min);
  o << "\n  x_max: ";
  vec(p.x_max);
  o << "\n  u_min: ";
  vec(p.u_min);
  o << "\n  u_max: ";
  vec(p.u_max);
  o << "\n  separation: " << p.separation
    << "\n  separation_recovery_acceleration: " << p.separation_recovery_acceleration << "\n  pairing: "
    << (p.pairing == core::CollisionPairing::kInterpolated ? "interpolated" : "window")
    << "\n  midpoint_collision_rows: " << (p.midpoint_collision_rows ? "true" : "false")
    << "\n  lane_margin: " << p.lane_margin << "\n  lane_roll_limit: " << p.lane_roll_limit
    << "\n  lane_pitch_limit: " << p.lane_pitch_limit << "\n  lane_reach: " << p.lane_reach
    << "\n  lane_first_knot: " << p.lane_first_knot << "\n  lane_climb_rate: " << p.lane_climb_rate
    << "\n  linear_solver: "
    << (p.linear_solver == core::LinearSolver::kStructured ? "structured" : "mumps")
    << "\n  max_iterations: " << p.max_iterations << "\n  cpu_time_budget: " << p.cpu_time_budget
    << "\n  tolerance: " << p.tolerance << "\n  acceptable_tolerance: " << p.acceptable_tolerance
    << "\n";
  o << "geofence:\n  center: [" << c.geofence.center.x() << ", " << c.geofence.center.y()
    << "]\n  size_x: " << c.geofence.size_x << "\n  size_y: " << c.geofence.size_y
    << "\n  z_min: " << c.geofence.z_min << "\n  z_max: " << c.geofence.z_max
    << "\n  inset: " << c.geofence_inset << "\ntracking_threshold: " << c.tracking_threshold
    << "\nretry_cold: " << (c.retry_cold ? "true" : "false")
    << "\nparallel_attempts: " << (c.parallel_attempts ? "true" : "false")
    << (c.parallel_attempts && !attempts_side_by_side(c)
            ? "  # not in effect: no cold retry, or MUMPS (not reentrant)"
            : "")
    << "\nspeculation: " << to_string(c.speculation)
    << "\nretry_separation: " << c.retry_separation
    << "  # [m]\nretry_goal_box: " << c.retry_goal_box
    << "  # [m]\nwarm_max_iterations: " << c.warm_max_iterations
    << "\ncold_max_iterations: " << c.cold_max_iterations
    << "\ncold_gate_iterations: " << c.cold_gate_iterations
    << "\nrelaxed_max_iterations: " << c.relaxed_max_iterations
    << "\nwarm_stall_iterations: " << c.warm_stall_iterations
    << "\ncold_stall_iterations: " << c.cold_stall_iterations << "\nstall_fraction: " << c.stall_fraction
    << "\ngoal_clearance_margin: " << c.goal_clearance_margin
    << "  # [m]\nrepublish_on_failure: " << (c.republish_on_failure ? "true" : "false")
    << "\nfallback_return_margin: " << c.fallback_return_margin
    << "\n";
  return o.str();
}

namespace {

// A run-folder row held while its world is a speculative branch.
struct HeldRow {
  const char* table;
  std::vector<double> values;
};

// Everything that changes as a simulation runs, but the optimizers' multipliers: a speculative
// branch is a copy of it (Flight::resolve).
struct World {
  std::vector<Plane> planes;
  std::mt19937_64 message_rng;
  std::multimap<double, PendingMessage> in_flight;  // by delivery time, FIFO for equal times
  SimResult result;
  std::map<std::pair<int, int>, bool> in_contact, in_hull_contact, in_crossing;
  double closest_sum = 0.0;
  std::uint64_t closest_samples = 0;
  // A branch holds its rows, written when it is kept.
  bool branch = false;
  std::vector<HeldRow> held;
};

// One interval's attempts: the one taken and the counts.
struct Attempts {
  core::PlanResult r;
  int attempts = 1;
  bool relaxed_used = false;
  core::SolveStatus first_status = core::SolveStatus::kSolved;
  int interval_iterations = 0;
  double t0 = 0.0;    // the problem's
  double w0 = 0.0;    // wall clock at the start [s]
  bool fresh = false;  // a new plan was shared
  std::uint32_t seq = 0;
};

// An interval whose warm attempt failed and whose retry at the smaller separation has ended, with
// the cold retry still running on its thread: the plane's cycle is left at its planning step.
struct Waiting {
  std::size_t plane = 0;
  long k = 0;
  double t = 0.0;
  core::ControlOutput out;
  Attempts a;  // the warm attempt's
  core::PlanResult relaxed;
  std::optional<core::TrajectoryOptimizer::Multipliers> kept;  // the retry optimizer's before it
};

class Flight {
 public:
  explicit Flight(const SimConfig& config);
  SimResult fly();

 private:
  // Physics step k, from plane `from` of its control cycle on (0: the whole step). false, with
  // *waiting filled, when a plane's interval waits for its cold retry (only with waiting set).
  bool step(World& w, long k, std::size_t from, Waiting* waiting);
  void deliver(World& w, double t);
  void measure(World& w, double t);
  bool plan(World& w, std::size_t i, long k, double t, const core::ControlOutput& out,
            Waiting* waiting);
  void take_relaxed(World& w, std::size_t i, Attempts* a, core::PlanResult&& attempt);
  void share(World& w, std::size_t i, double t, Attempts* a);
  void record(World& w, std::size_t i, double t, const Attempts& a, double wall);
  void finish_cycle(World& w, std::size_t i, double t, const core::ControlOutput& out);
  void check(World& w, double t, bool control_tick);
  void integrate(World& w);
  // Flies on from a waiting interval in a branch (as if the cold retry fails) while the cold
  // retry runs, then keeps the branch or, if the cold retry gave the plan, goes back.
  void resolve(World& w, Waiting&& q, long* k, std::size_t* from);
  void emit(World& w, const char* table, std::vector<double> row);
  bool awaited(const AttemptThread& attempt) const;
  bool second_core_free() const;  // no awaited cold retry is still running
  bool doomed() const;            // an enclosing branch's cold retry has the plan

  const SimConfig& config_;
  double wall_start_;
  double cpu_start_;
  core::AircraftParameters nominal_params_;
  core::FlightModel nominal_;
  core::AirframeBox box_;
  core::AirframeShape airframe_;
  double dt_;
  int mocap_every_;
  int control_every_;
  double period_;
  double big_t_;
  long steps_;
  int n_;
  double gust_decay_;
  double gust_kick_;
  RunFolder run_;
  std::vector<PlaneSolvers> solvers_;
  World world_;
  std::bernoulli_distribution lost_;
  std::bernoulli_distribution held_back_;
  std::uniform_real_distribution<double> jitter_{0.0, 1.0};
  std::uint64_t speculations_ = 0;
  std::uint64_t rolled_back_ = 0;
  // The cold retries awaited by the branches being flown, outermost first.
  std::vector<AttemptThread*> awaited_;
  // Set when one of them has a plan, which dooms the branch being flown (and any inside it):
  // the attempts of a branch stop at their next iteration then. Never set otherwise, so that a
  // branch that is kept never had an attempt stopped.
  std::atomic<bool> doom_{false};
  void stop_awaiting();  // the innermost awaited cold retry has been taken
};

Flight::Flight(const SimConfig& config)
    : config_(config),
      wall_start_(wall_seconds()),
      cpu_start_(process_cpu_seconds()),
      nominal_params_(core::load_aircraft(config.aircraft_file)),
      nominal_(nominal_params_),
      box_(core::AirframeBox::of(nominal_params_)),  // the shape's hull
      airframe_(core::AirframeShape::of(nominal_params_)),
      dt_(config.world.physics_step),
      mocap_every_(static_cast<int>(std::lround(1.0 / (config.world.mocap_rate * dt_)))),
      control_every_(static_cast<int>(std::lround(config.controller.control_period / dt_))),
      period_(config.controller.control_period),
      big_t_(config.controller.replan_interval),
      steps_(std::lround(config.scenario.duration / dt_)),
      n_(config.scenario.planes),
      gust_decay_(std::exp(-dt_ / config.world.gust_time_constant)),
      gust_kick_(config.world.gust_sigma * std::sqrt(1.0 - gust_decay_ * gust_decay_)),
      run_(config.out_dir.empty() ? RunFolder() : RunFolder(config.out_dir)),
      lost_(config.messages.loss),
      held_back_(config.messages.reorder) {
  const WorldSettings& ws = config_.world;
  run_.write_file("config.yaml", to_yaml(config_));
  std::vector<std::string> cols = {"t", "plane"};
  for (const auto& c : state_columns("")) cols.push_back(c);
  for (const auto& c : {"vx_W", "vy_W", "vz_W", "wind_x", "wind_y", "wind_z"}) cols.push_back(c);
  run_.open_csv("truth", cols);
  cols = {"t", "plane", "stamp"};
  for (const auto& c : state_columns("")) cols.push_back(c);
  run_.open_csv("estimates", cols);
  run_.open_csv("commands", {"t", "plane", "mode", "armed", "aileron", "elevator", "rudder",
                             "throttle", "u_aileron_rate", "u_elevator_rate", "u_rudder_rate",
                             "tracking", "x_d", "y_d", "z_d", "tracking_error"});
  run_.open_csv("plans", {"t_request", "plane", "t0", "status", "usable", "iterations",
                          "solve_wall_time", "solver_time", "overrun", "cost", "max_defect",
                          "min_clearance_margin", "collision_constraints", "peers_considered",
                          "peers_total", "h", "sequence", "attempts", "relaxed",
                          "recovering_peers", "first_status", "iterations_all", "lane_rows"});
  cols = {"plane", "sequence", "t0", "k", "t"};
  for (const auto& c : state_columns("")) cols.push_back(c);
  for (const auto& c : {"u_aileron_rate", "u_elevator_rate", "u_rudder_rate", "u_throttle"}) {
    cols.push_back(c);
  }
  run_.open_csv("plan_knots", cols);
  run_.open_csv("distances", {"t", "closest_pair_distance", "plane_a", "plane_b",
                              "min_box_distance", "min_part_distance"});
  run_.open_csv("events", {"t", "plane", "other", "event", "value"});
  // Event codes (docs/run-folder.md): 1 activation, 2 collision start, 3 altitude violation,
  // 4 geofence violation, 5 fallback start, 6 solve failed, 7 overrun, 8 hull contact start.

  // Planes: pattern, launch, truth model with model error, controller, optimizer.
  const core::TrimResult trim = core::trim_level_flight(nominal_, config_.controller.cruise_speed);
  if (!trim.converged) throw std::invalid_argument("sim: no trim at the cruise speed");
  core::GoalShape shape;
  shape.trim = trim.x;
  shape.speed = config_.controller.cruise_speed;
  shape.lookahead = config_.controller.horizon;
  shape.gravity = nominal_params_.gravity;

  world_.planes.resize(static_cast<std::size_t>(n_));
  solvers_.resize(static_cast<std::size_t>(n_));
  for (int i = 0; i < n_; ++i) {
    Plane& pl = world_.planes[static_cast<std::size_t>(i)];
    PlaneSolvers& s = solvers_[static_cast<std::size_t>(i)];
    pl.id = static_cast<core::AgentId>(i + 1);
    const double altitude = config_.scenario.altitude + config_.scenario.altitude_step * i;
    std::unique_ptr<core::ReferencePattern> pattern;
    if (config_.scenario.name == "box") {
      core::BoxPatternSettings b;
      b.altitude = altitude;
      b.clockwise = (i % 2) == 1;
      b.corner_radius = config_.scenario.corner_radius;
      pattern = std::make_unique<core::BoxPattern>(b, shape);
    } else {
      core::SearchPatternSettings sp;
      sp.altitude = altitude;
      sp.seed = stream(config_.seed, static_cast<std::uint64_t>(i), kSearch)();
      pattern = std::make_unique<core::SearchPattern>(sp, shape);
    }
    // Box: each plane thrown along the middle of a different edge of its own pattern (a throw
    // into a corner, close to the fence, leaves no room to turn). Search: spread on a circle.
    double fraction = static_cast<double>(i) / n_;
    if (const auto* b = dynamic_cast<const core::BoxPattern*>(pattern.get())) {
      fraction = b->edge_middle(i) / b->perimeter();
      // Alternating boxes of 2-4 planes: launched at edge middles (in counter-clockwise loop
      // terms: 0 bottom, 1 right, 2 top, 3 left) chosen so that clockwise/counter-clockwise
      // pairs first meet after about 1.15-1.7 s (a gap of at least half the loop), with one
      // pair of the 4-plane layout at 0.6 s (no 4-point layout avoids it). The edge-middle
      // layout in flight order made the first pair meet at a corner 0.6 s after the throw,
      // where the later plane's first cold solves found no plan (docs/controller.md).
      static constexpr int kEdges[3][4] = {{0, 2, 0, 0}, {0, 2, 3, 0}, {0, 2, 3, 1}};
      if (n_ >= 2 && n_ <= 4) {
        const double s_ccw = b->edge_middle(kEdges[n_ - 2][i]);
        // The clockwise pattern is the mirror image in y: its own arc length s' reaches the
        // counter-clockwise loop's point s at s' = P/2 - s.
        const double s_own = (i % 2 == 1) ? 0.5 * b->perimeter() - s_ccw : s_ccw;
        fraction = std::fmod(s_own / b->perimeter() + 1.0, 1.0);
      }
    }
    Eigen::Vector3d p_launch;
    double yaw = 0.0;
    pattern->launch_pose(fraction, &p_launch, &yaw);
    const Eigen::Vector3d heading(std::cos(yaw), std::sin(yaw), 0.0);

    core::RecedingHorizonSettings cs = config_.controller;
    if (cs.goal_clearance > 0.0) {
      cs.goal_clearance =
          std::max(cs.goal_clearance, config_.planner.separation + config_.goal_clearance_margin);
    }
    cs.return_center = config_.geofence.center;
    cs.return_half_extent =
        Eigen::Vector2d(0.5 * config_.geofence.size_x, 0.5 * config_.geofence.size_y).array() -
        config_.fallback_return_margin;
    // Goals inside the planner's position bounds (the geofence less its inset) and a little more.
    for (int a = 0; a < 3; ++a) {
      cs.goal_min(a) = config_.planner.x_min(kPx + a) + 0.1;
      cs.goal_max(a) = config_.planner.x_max(kPx + a) - 0.1;
    }
    {
      const int groups = config_.replan_phases == 0 ? n_ : config_.replan_phases;
      const double phase = big_t_ * static_cast<double>(i % groups) / groups;
      cs.replan_phase = period_ * std::round(phase / period_);
    }
    if (config_.fallback_to_pattern_altitude) cs.fallback_altitude = altitude;
    cs.activation_normal = heading;
    cs.activation_offset = heading.dot(p_launch);
    pl.controller.emplace(nominal_, pl.id, cs, std::move(pattern));
    s.optimizer = std::make_unique<core::TrajectoryOptimizer>(nominal_, config_.planner);
    if (config_.retry_separation > 0.0 && config_.retry_separation <= config_.planner.separation) {
      core::PlannerSettings relaxed = config_.planner;
      relaxed.separation = config_.retry_separation;
      for (int a = 0; a < 3; ++a) {
        relaxed.final_box(kPx + a) = std::max(relaxed.final_box(kPx + a), config_.retry_goal_box);
      }
      s.retry_optimizer = std::make_unique<core::TrajectoryOptimizer>(nominal_, relaxed);
      if (attempts_side_by_side(config_) && config_.cold_gate_iterations > 0) {
        s.relaxed_optimizer = std::make_unique<core::TrajectoryOptimizer>(nominal_, relaxed);
      }
    }
    if (attempts_side_by_side(config_)) {
      s.cold_optimizer = std::make_unique<core::TrajectoryOptimizer>(nominal_, config_.planner);
      s.cold_attempt = std::make_unique<AttemptThread>();
    }
    pl.fence.emplace(config_.geofence);

    std::mt19937_64 model_rng = stream(config_.seed, static_cast<std::uint64_t>(i), kModel);
    s.truth_model = std::make_unique<core::FlightModel>(
        perturbed(nominal_params_, ws.model_error, model_rng));
    std::mt19937_64 launch_rng = stream(config_.seed, static_cast<std::uint64_t>(i), kLaunch);
    std::normal_distribution<double> g(0.0, 1.0);
    pl.x = trim.x;
    pl.x.segment<3>(kPx) = p_launch - ws.launch_lead * heading;
    for (int a = 0; a < 3; ++a) pl.x(kPx + a) += ws.launch_position_noise * g(launch_rng);
    pl.x(core::ix::kYaw) = yaw;
    for (int a = 0; a < 3; ++a) pl.x(core::ix::kRoll + a) += ws.launch_attitude_noise * g(launch_rng);
    pl.x.segment<3>(core::ix::kVx) *= 1.0 + ws.launch_speed_noise * g(launch_rng) /
                                                config_.controller.cruise_speed;
    pl.u_world = trim.u;
    pl.mocap_rng = stream(config_.seed, static_cast<std::uint64_t>(i), kMocap);
    pl.wind_rng = stream(config_.seed, static_cast<std::uint64_t>(i), kWind);
    pl.summary.id = pl.id;
  }
  world_.message_rng = stream(config_.seed, 0, kMessages);
  world_.result.min_distance = std::numeric_limits<double>::infinity();
  world_.result.min_box_distance = std::numeric_limits<double>::infinity();
  world_.result.min_part_distance = std::numeric_limits<double>::infinity();
}

void Flight::emit(World& w, const char* table, std::vector<double> row) {
  if (w.branch) {
    w.held.push_back(HeldRow{table, std::move(row)});
  } else {
    run_.row(table, row);
  }
}

bool Flight::awaited(const AttemptThread& attempt) const {
  return std::find(awaited_.begin(), awaited_.end(), &attempt) != awaited_.end();
}

void Flight::stop_awaiting() {
  awaited_.back()->signal_when_usable(nullptr);
  awaited_.pop_back();
  doom_.store(std::any_of(awaited_.begin(), awaited_.end(),
                          [](const AttemptThread* a) { return a->usable_flag()->load(); }));
}

bool Flight::second_core_free() const {
  return std::all_of(awaited_.begin(), awaited_.end(),
                     [](const AttemptThread* a) { return a->done(); });
}

bool Flight::doomed() const {
  return std::any_of(awaited_.begin(), awaited_.empty() ? awaited_.end() : awaited_.end() - 1,
                     [](const AttemptThread* a) { return a->usable_flag()->load(); });
}

SimResult Flight::fly() {
  World& w = world_;
  long k = 0;
  std::size_t from = 0;
  while (k <= steps_) {
    Waiting waiting;
    if (step(w, k, from, config_.speculation == Speculation::kOff ? nullptr : &waiting)) {
      ++k;
      from = 0;
    } else {
      resolve(w, std::move(waiting), &k, &from);
    }
  }

  SimResult result = std::move(w.result);
  result.duration = config_.scenario.duration;
  result.mean_closest_pair = w.closest_samples ? w.closest_sum / w.closest_samples : 0.0;
  result.speculations = speculations_;
  result.speculations_rolled_back = rolled_back_;
  for (Plane& pl : w.planes) {
    PlaneSummary s = pl.summary;
    s.controller = pl.controller->stats();
    s.tracking_error_mean = s.tracking_samples ? pl.tracking_error_sum / s.tracking_samples : 0.0;
    s.solve_wall_mean = s.solves ? pl.solve_wall_sum / s.solves : 0.0;
    s.iterations_mean = s.solves ? pl.iterations_sum / s.solves : 0.0;
    s.altitude_violations = pl.fence->altitude_violations();
    s.geofence_violations = pl.fence->horizontal_violations();
    s.time_outside = pl.fence->time_outside();
    result.planes.push_back(s);
  }
  run_.flush();
  result.wall_time = wall_seconds() - wall_start_;
  result.cpu_time = process_cpu_seconds() - cpu_start_;
  run_.write_file("summary.yaml", summary_yaml(config_, result));
  return result;
}

bool Flight::step(World& w, long k, std::size_t from, Waiting* waiting) {
  const double t = dt_ * static_cast<double>(k);
  if (from == 0) {
    deliver(w, t);                          // 1. plans due for delivery
    if (k % mocap_every_ == 0) measure(w, t);  // 2. mocap frames
  }
  // 3. Control cycles (from the second mocap frame on).
  const bool control_tick = k % control_every_ == 0 && k >= mocap_every_;
  if (control_tick) {
    for (std::size_t i = from; i < w.planes.size(); ++i) {
      const core::ControlOutput out = w.planes[i].controller->update(t, w.planes[i].mocap.last);
      if (out.planning_due && !plan(w, i, k, t, out, waiting)) return false;
      finish_cycle(w, i, t, out);
    }
  }
  check(w, t, control_tick);     // 4. collisions, distances and the geofence
  if (k < steps_) integrate(w);  // 5. the truth over one step
  return true;
}

void Flight::deliver(World& w, double t) {
  while (!w.in_flight.empty() && w.in_flight.begin()->first <= t + 1e-9) {
    const PendingMessage& m = w.in_flight.begin()->second;
    Plane& to = w.planes[m.to - 1];
    if (to.controller->receive(m.plan) != core::PlanRejection::kAccepted) {
      ++to.summary.plans_rejected;
    }
    ++to.summary.plans_received;
    w.in_flight.erase(w.in_flight.begin());
  }
}

void Flight::measure(World& w, double t) {
  const WorldSettings& ws = config_.world;
  std::normal_distribution<double> g(0.0, 1.0);
  const double frame_dt = mocap_every_ * dt_;
  for (Plane& pl : w.planes) {
    const Eigen::Vector3d p_true = pl.x.segment<3>(kPx);
    const Eigen::Matrix3d r_true = core::rotation_matrix(pl.x.segment<3>(core::ix::kRoll));
    Eigen::Vector3d p_m = p_true, noise_att;
    for (int a = 0; a < 3; ++a) p_m(a) += ws.position_noise * g(pl.mocap_rng);
    for (int a = 0; a < 3; ++a) noise_att(a) = ws.attitude_noise * g(pl.mocap_rng);
    Eigen::Matrix3d r_m = r_true;
    if (noise_att.norm() > 0.0) {
      r_m = r_true * Eigen::AngleAxisd(noise_att.norm(), noise_att.normalized()).toRotationMatrix();
    }
    core::MeasuredState& m = pl.mocap.last;
    m.agent_id = pl.id;
    m.stamp = t;
    m.frame_number = pl.mocap.frames++;
    m.p_W = p_m;
    m.euler_zyx = core::euler_from_rotation(r_m);
    if (pl.mocap.has_previous) {
      m.v_W = (p_m - pl.mocap.p_prev) / frame_dt;
      const Eigen::AngleAxisd d(pl.mocap.r_prev.transpose() * r_m);
      m.w_B = d.axis() * d.angle() / frame_dt;
      m.quality = core::StateQuality::kValid;
    } else {
      m.quality = core::StateQuality::kFirstFrame;
    }
    pl.mocap.p_prev = p_m;
    pl.mocap.r_prev = r_m;
    pl.mocap.has_previous = true;
  }
}

bool Flight::plan(World& w, std::size_t i, long k, double t, const core::ControlOutput& out,
                  Waiting* waiting) {
  Plane& pl = w.planes[i];
  PlaneSolvers& s = solvers_[i];
  const core::PlanningProblem* problem = pl.controller->planning_problem();
  Attempts a;
  a.w0 = wall_seconds();
  a.t0 = problem->t0;
  // Up to three attempts, the first usable one taken: warm (from the previous plan and its
  // multipliers), then, if that fails, cold from the straight-line guess (a warm start near a
  // previous plan can sit in a poor basin during an encounter), then at the retry separation.
  // With parallel attempts the cold one starts beside the warm one on a second thread and its
  // own optimizer, and the last beside the cold one; the one taken, the multipliers left for the
  // next warm start and the counts are those of one attempt after the other.
  core::PlanningProblem first = *problem;
  if (problem->initial_guess != nullptr) {
    first.max_iterations = config_.warm_max_iterations;
    if (config_.retry_cold) {
      first.stall_iterations = config_.warm_stall_iterations;
      first.stall_fraction = config_.stall_fraction;
    }
  }
  const bool cold_due = config_.retry_cold && problem->initial_guess != nullptr;
  core::PlanningProblem cold = *problem;
  cold.initial_guess = nullptr;
  cold.warm_start_multipliers = false;
  cold.max_iterations = config_.cold_max_iterations;
  if (s.retry_optimizer) {
    cold.stall_iterations = config_.cold_stall_iterations;
    cold.stall_fraction = config_.stall_fraction;
  }
  core::PlanningProblem relaxed = *problem;
  relaxed.warm_start_multipliers = false;  // that optimizer's last multipliers are old
  relaxed.max_iterations = config_.relaxed_max_iterations;
  // The cold retry's gate: past it only if the retry at retry_separation has no plan.
  std::shared_ptr<RelaxedOutcome> outcome;
  if (config_.cold_gate_iterations > 0 && s.retry_optimizer) {
    outcome = std::make_shared<RelaxedOutcome>();
    cold.gate_iterations = config_.cold_gate_iterations;
    cold.gate = [outcome](const std::atomic<bool>* c) { return outcome->cold_goes_on(c); };
  }
  // A gate of one iteration answered before the cold retry starts (it always is: the retry at
  // retry_separation runs first or beside the warm attempt): with that retry's plan in hand, the
  // cold retry would stop at its first iteration's callback, which Ipopt calls before it tests
  // convergence, so it could give a plan only if the straight-line guess were already optimal.
  // It is not started; it counts as a retry stopped at its gate, after no iterations.
  auto cold_retry = [&](bool relaxed_usable) {
    if (relaxed_usable && outcome != nullptr && cold.gate_iterations == 1) {
      core::PlanResult r;
      r.status = core::SolveStatus::kBudgetExceeded;
      r.stopped_at_gate = true;
      r.message = "not started: the retry at the retry separation has a plan (gate of 1)";
      return r;
    }
    return s.optimizer->solve(cold);
  };
  if (w.branch) {
    // A doomed branch's attempts stop at their next iteration (those on a thread of their own,
    // or beside one, stop on that thread's flags instead).
    first.cancel = cold.cancel = relaxed.cancel = &doom_;
  }
  // The cold retry runs on the plane's thread unless that thread's attempt is awaited by a
  // branch (Flight::resolve); it starts beside the warm attempt if no awaited cold retry still
  // holds the second core, else only once the warm attempt has failed.
  const bool threaded = cold_due && s.cold_attempt != nullptr && !awaited(*s.cold_attempt);
  const bool early = threaded && second_core_free();
  // With the gate, the retry at retry_separation is wanted whenever the warm attempt fails (the
  // cold retry goes past its gate only if that retry has no plan), so it is the one started
  // beside the warm attempt, and the cold retry runs after it, on this thread, as one after the
  // other. No branch is flown: nothing is left running once the interval's attempts are known.
  const bool relaxed_early = early && outcome != nullptr && s.relaxed_optimizer != nullptr;
  if (relaxed_early) {
    s.cold_attempt->start(s.relaxed_optimizer.get(), relaxed);
  } else if (early) {
    s.cold_attempt->start(s.cold_optimizer.get(), cold);
  }

  a.r = s.optimizer->solve(first);
  a.first_status = a.r.status;
  a.interval_iterations = a.r.iterations;
  if (!a.r.usable() && cold_due) {
    std::optional<core::PlanResult> relaxed_result;  // beside the warm or the cold attempt
    if (relaxed_early) {
      relaxed_result = s.cold_attempt->result();
      outcome->set(relaxed_result->usable());
      a.r = cold_retry(relaxed_result->usable());  // stops at its gate if the retry has a plan
      if (a.r.usable()) {
        relaxed_result.reset();
      } else if (relaxed_result->usable()) {
        // As if the retry had run on its usual optimizer.
        s.retry_optimizer->set_multipliers(s.relaxed_optimizer->multipliers());
      }
    } else if (threaded) {
      if (!early) s.cold_attempt->start(s.cold_optimizer.get(), cold);
      // The last attempt beside the cold one, stopped as soon as that one has a plan.
      std::optional<core::TrajectoryOptimizer::Multipliers> kept;
      if (s.retry_optimizer) {
        kept = s.retry_optimizer->multipliers();
        core::PlanningProblem p = relaxed;
        p.cancel = s.cold_attempt->usable_flag();
        relaxed_result = s.retry_optimizer->solve(p);
        if (outcome) outcome->set(relaxed_result->usable());
      }
      // The cold retry still running, and what follows if it fails known: fly on meanwhile.
      const bool wait = config_.speculation == Speculation::kAlways ||
                        (!s.cold_attempt->done() && !s.cold_attempt->usable_flag()->load());
      if (waiting != nullptr && relaxed_result && wait) {
        waiting->plane = i;
        waiting->k = k;
        waiting->t = t;
        waiting->out = out;
        waiting->a = std::move(a);
        waiting->relaxed = std::move(*relaxed_result);
        waiting->kept = std::move(kept);
        return false;
      }
      a.r = s.cold_attempt->result();
      if (a.r.usable()) {
        // As if the cold attempt had run on the warm optimizer and nothing after it.
        s.optimizer->set_multipliers(s.cold_optimizer->multipliers());
        if (kept) s.retry_optimizer->set_multipliers(*kept);
      }
    } else {
      // One after the other. With the gate the retry at retry_separation comes first (it does not
      // depend on the cold retry), and is taken only if the cold retry fails, as above.
      std::optional<core::TrajectoryOptimizer::Multipliers> kept;
      if (outcome) {
        kept = s.retry_optimizer->multipliers();
        relaxed_result = s.retry_optimizer->solve(relaxed);
        outcome->set(relaxed_result->usable());
      }
      a.r = cold_retry(relaxed_result && relaxed_result->usable());
      if (a.r.usable() && kept) {
        s.retry_optimizer->set_multipliers(*kept);
        relaxed_result.reset();
      }
    }
    a.interval_iterations += a.r.iterations;
    ++a.attempts;
    ++pl.summary.retries;
    if (a.r.stopped_at_gate) ++pl.summary.retries_gated;
    if (!a.r.usable() && relaxed_result) take_relaxed(w, i, &a, std::move(*relaxed_result));
  } else if (early) {
    s.cold_attempt->cancel();
  }
  if (!a.r.usable() && s.retry_optimizer && !a.relaxed_used) {
    take_relaxed(w, i, &a, s.retry_optimizer->solve(relaxed));
  }
  const double wall = wall_seconds() - a.w0;
  share(w, i, t, &a);
  record(w, i, t, a, wall);
  return true;
}

void Flight::take_relaxed(World& w, std::size_t i, Attempts* a, core::PlanResult&& attempt) {
  a->r = std::move(attempt);
  a->interval_iterations += a->r.iterations;
  ++a->attempts;
  a->relaxed_used = true;
  ++w.planes[i].summary.separation_retries;
  if (a->r.usable()) ++w.planes[i].summary.separation_rescues;
}

void Flight::share(World& w, std::size_t i, double t, Attempts* a) {
  Plane& pl = w.planes[i];
  std::optional<core::SharedPlan> shared = pl.controller->accept(a->r, t);
  a->fresh = shared.has_value();
  if (!shared && config_.republish_on_failure) {
    shared = pl.controller->current_shared_plan(t);
    if (shared) {
      ++pl.summary.republished;
    } else if ((shared = pl.controller->fallback_shared_plan(t))) {
      ++pl.summary.fallback_plans;
    }
  }
  a->seq = a->fresh ? shared->sequence : 0;
  if (!shared) return;
  for (Plane& other : w.planes) {
    if (other.id == pl.id) continue;
    if (lost_(w.message_rng)) {
      ++other.summary.plans_lost;
      continue;
    }
    double delay = config_.messages.delay + config_.messages.jitter * jitter_(w.message_rng);
    if (held_back_(w.message_rng)) {
      delay += config_.messages.reorder_hold;
      ++other.summary.plans_held_back;
    }
    w.in_flight.emplace(t + delay, PendingMessage{other.id, *shared});
  }
}

void Flight::record(World& w, std::size_t i, double t, const Attempts& a, double wall) {
  Plane& pl = w.planes[i];
  const core::PlanResult& r = a.r;
  ++pl.summary.solves;
  pl.solve_wall_sum += wall;
  pl.iterations_sum += a.interval_iterations;
  pl.summary.solve_wall_max = std::max(pl.summary.solve_wall_max, wall);
  const bool overrun = wall > big_t_;
  if (overrun) {
    ++pl.summary.overruns;
    emit(w, "events", {t, static_cast<double>(pl.id), 0, 7, wall});
  }
  if (!r.usable()) {
    emit(w, "events", {t, static_cast<double>(pl.id), 0, 6, static_cast<double>(r.status)});
  }
  emit(w, "plans", {t, static_cast<double>(pl.id), a.t0, static_cast<double>(r.status),
                    r.usable() ? 1.0 : 0.0, static_cast<double>(r.iterations), wall, r.solve_time,
                    overrun ? 1.0 : 0.0, r.cost, r.max_defect, r.min_clearance_margin,
                    static_cast<double>(r.collision_constraints),
                    static_cast<double>(r.peers_considered), static_cast<double>(r.peers_total),
                    r.plan.empty() ? 0.0 : r.plan.time_step(), static_cast<double>(a.seq),
                    static_cast<double>(a.attempts), a.relaxed_used ? 1.0 : 0.0,
                    static_cast<double>(r.recovering_peers),
                    static_cast<double>(static_cast<int>(a.first_status)),
                    static_cast<double>(a.interval_iterations),
                    static_cast<double>(r.lane_rows)});
  if (!a.fresh) return;
  const auto& xs = r.plan.knot_states();
  const auto& us = r.plan.knot_inputs();
  for (std::size_t kk = 0; kk < xs.size(); ++kk) {
    std::vector<double> row = {static_cast<double>(pl.id), static_cast<double>(a.seq),
                               r.plan.start_time(), static_cast<double>(kk),
                               r.plan.knot_time(static_cast<int>(kk))};
    append(&row, xs[kk]);
    for (int j = 0; j < core::kNu; ++j) row.push_back(us[kk](j));
    emit(w, "plan_knots", std::move(row));
  }
}

void Flight::finish_cycle(World& w, std::size_t i, double t, const core::ControlOutput& out) {
  Plane& pl = w.planes[i];
  // The servos move each surface to the commanded deflection over the cycle (within the rate
  // limit); the throttle is direct.
  const core::AircraftParameters& tp = solvers_[i].truth_model->parameters();
  const double cmd[3] = {out.command.aileron, out.command.elevator, out.command.rudder};
  for (int a = 0; a < 3; ++a) {
    pl.u_world(a) = std::clamp((cmd[a] - pl.x(core::ix::kAileron + a)) / period_,
                               -tp.surface_rate_limit, tp.surface_rate_limit);
  }
  pl.u_world(core::iu::kThrottle) = std::clamp(out.command.throttle, 0.0, 1.0);

  // Logs and statistics.
  double err = std::numeric_limits<double>::quiet_NaN();
  if (out.tracking) {
    err = (pl.x.segment<3>(kPx) - out.p_desired).norm();
    ++pl.summary.tracking_samples;
    if (err < config_.tracking_threshold) ++pl.summary.tracking_within;
    pl.tracking_error_sum += err;
    pl.summary.tracking_error_max = std::max(pl.summary.tracking_error_max, err);
  }
  const core::CommandMode mode = pl.controller->mode();
  if (mode != pl.last_mode) {
    if (pl.last_mode == core::CommandMode::kPassive) {
      emit(w, "events", {t, static_cast<double>(pl.id), 0, 1, 0});
    }
    if (mode == core::CommandMode::kFallback) {
      emit(w, "events", {t, static_cast<double>(pl.id), 0, 5, 0});
    }
    pl.last_mode = mode;
  }
  std::vector<double> row = {t, static_cast<double>(pl.id)};
  append(&row, pl.x);
  const Eigen::Vector3d v_W = pl.ground_velocity();
  for (int a = 0; a < 3; ++a) row.push_back(v_W(a));
  for (int a = 0; a < 3; ++a) row.push_back(pl.wind(a));
  emit(w, "truth", std::move(row));
  row = {t, static_cast<double>(pl.id), pl.mocap.last.stamp};
  append(&row, out.x_estimate);
  emit(w, "estimates", std::move(row));
  emit(w, "commands", {t, static_cast<double>(pl.id), static_cast<double>(out.command.mode),
                       out.command.armed ? 1.0 : 0.0, out.command.aileron, out.command.elevator,
                       out.command.rudder, out.command.throttle, out.u(0), out.u(1), out.u(2),
                       out.tracking ? 1.0 : 0.0, out.p_desired.x(), out.p_desired.y(),
                       out.p_desired.z(), err});
}

void Flight::check(World& w, double t, bool control_tick) {
  SimResult& result = w.result;
  double closest = std::numeric_limits<double>::infinity(), closest_box = closest,
         closest_part = closest;
  int ca = 0, cb = 0;
  for (int a = 0; a < n_; ++a) {
    for (int b = a + 1; b < n_; ++b) {
      const Plane& pa = w.planes[static_cast<std::size_t>(a)];
      const Plane& pb = w.planes[static_cast<std::size_t>(b)];
      const double d = (pa.x.segment<3>(kPx) - pb.x.segment<3>(kPx)).norm();
      if (d < closest) {
        closest = d;
        ca = a;
        cb = b;
      }
      const core::AirframePose qa{pa.x.segment<3>(kPx),
                                  core::rotation_matrix(pa.x.segment<3>(core::ix::kRoll))};
      const core::AirframePose qb{pb.x.segment<3>(kPx),
                                  core::rotation_matrix(pb.x.segment<3>(core::ix::kRoll))};
      // A collision: parts of the two airframes intersect. A hull contact: their bounding
      // boxes do (a near miss unless parts touch too).
      const bool hull_contact = core::airframes_intersect(box_, qa, box_, qb);
      const bool contact = core::airframes_intersect(airframe_, qa, airframe_, qb);
      bool& was_hull = w.in_hull_contact[{a, b}];
      if (hull_contact && !was_hull) {
        ++result.hull_contacts;
        emit(w, "events", {t, static_cast<double>(pa.id), static_cast<double>(pb.id), 8, d});
      }
      was_hull = hull_contact;
      bool& was = w.in_contact[{a, b}];
      if (contact && !was) {
        ++result.collisions;
        emit(w, "events", {t, static_cast<double>(pa.id), static_cast<double>(pb.id), 2, d});
      }
      was = contact;
      bool& crossing = w.in_crossing[{a, b}];
      // The rule of core::metrics::pair_crossings, online.
      if (d < core::metrics::kCrossingEnter && !crossing) ++result.pair_crossings;
      crossing = d < core::metrics::kCrossingEnter
                     ? true
                     : (d > core::metrics::kCrossingRearm ? false : crossing);
      if (d < 1.5) {
        closest_box = std::min(closest_box, core::airframe_distance(box_, qa, box_, qb));
        closest_part =
            std::min(closest_part, core::airframe_distance(airframe_, qa, airframe_, qb));
      }
    }
  }
  if (n_ > 1) {
    result.min_distance = std::min(result.min_distance, closest);
    result.min_box_distance = std::min(result.min_box_distance, closest_box);
    result.min_part_distance = std::min(result.min_part_distance, closest_part);
    if (control_tick) {
      w.closest_sum += closest;
      ++w.closest_samples;
      emit(w, "distances", {t, closest, static_cast<double>(ca + 1), static_cast<double>(cb + 1),
                            std::isfinite(closest_box) ? closest_box : -1.0,
                            std::isfinite(closest_part) ? closest_part : -1.0});
    }
  }
  for (Plane& pl : w.planes) {
    pl.fence->update(t, dt_, pl.x.segment<3>(kPx));
    if (pl.fence->altitude_violations() > pl.last_altitude_violations) {
      emit(w, "events", {t, static_cast<double>(pl.id), 0, 3, pl.x(core::ix::kPz)});
      pl.last_altitude_violations = pl.fence->altitude_violations();
    }
    if (pl.fence->horizontal_violations() > pl.last_geofence_violations) {
      emit(w, "events", {t, static_cast<double>(pl.id), 0, 4,
                         pl.fence->fence().margin(pl.x.segment<3>(kPx))});
      pl.last_geofence_violations = pl.fence->horizontal_violations();
    }
  }
  if (control_tick && !w.branch && std::fmod(t + 1e-9, big_t_) < period_) run_.flush();
}

void Flight::integrate(World& w) {
  // RK4, wind linear over the step.
  for (std::size_t i = 0; i < w.planes.size(); ++i) {
    Plane& pl = w.planes[i];
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Vector3d wind_next = pl.wind;
    for (int a = 0; a < 3; ++a) {
      wind_next(a) = gust_decay_ * pl.wind(a) + gust_kick_ * g(pl.wind_rng);
    }
    const Eigen::Vector3d w_rate = (wind_next - pl.wind) / dt_;
    const Eigen::Vector3d w_mid = 0.5 * (pl.wind + wind_next);
    const core::FlightModel& m = *solvers_[i].truth_model;
    const StateVector k1 = world_rate(m, pl.x, pl.u_world, pl.wind, w_rate);
    const StateVector k2 = world_rate(m, pl.x + 0.5 * dt_ * k1, pl.u_world, w_mid, w_rate);
    const StateVector k3 = world_rate(m, pl.x + 0.5 * dt_ * k2, pl.u_world, w_mid, w_rate);
    const StateVector k4 = world_rate(m, pl.x + dt_ * k3, pl.u_world, wind_next, w_rate);
    pl.x += dt_ / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    pl.wind = wind_next;
  }
}

void Flight::resolve(World& w, Waiting&& q, long* k, std::size_t* from) {
  const std::size_t i = q.plane;
  PlaneSolvers& s = solvers_[i];
  ++speculations_;
  // The branch saves the multipliers it may change: every plane's optimizers but the cold
  // retries', whose multipliers count only when handed over right after their attempt.
  std::vector<core::TrajectoryOptimizer::Multipliers> saved;
  for (const PlaneSolvers& o : solvers_) {
    saved.push_back(o.optimizer->multipliers());
    if (o.retry_optimizer) saved.push_back(o.retry_optimizer->multipliers());
  }

  // As if the cold retry fails: the retry at the smaller separation is taken, and the flight
  // goes on from the plane's cycle, with the cold retry's iterations and the interval's wall
  // time (both only counted and logged) filled in when it ends. The branch holds its rows.
  std::vector<HeldRow> w_held = std::move(w.held);  // not copied: they stay w's
  w.held.clear();
  World b = w;
  w.held = std::move(w_held);
  b.branch = true;
  Attempts a = q.a;
  ++a.attempts;
  ++b.planes[i].summary.retries;
  take_relaxed(b, i, &a, std::move(q.relaxed));
  share(b, i, q.t, &a);
  finish_cycle(b, i, q.t, q.out);
  long kb = q.k;
  std::size_t fb = i + 1;
  // Speculation::kAlways flies each branch at least one interval on, even if the cold retry
  // has ended (so that tests take both ways out of a branch).
  const long until = config_.speculation == Speculation::kAlways
                         ? q.k + std::lround(big_t_ / dt_)
                         : q.k;
  awaited_.push_back(s.cold_attempt.get());
  s.cold_attempt->signal_when_usable(&doom_);
  while (kb <= steps_ && (kb < until || !s.cold_attempt->done()) &&
         !s.cold_attempt->usable_flag()->load() && !doomed()) {
    Waiting inner;  // a branch may wait for a cold retry of its own, in a branch of its own
    if (step(b, kb, fb, &inner)) {
      ++kb;
      fb = 0;
    } else {
      resolve(b, std::move(inner), &kb, &fb);
    }
  }
  if (doomed()) {
    // An enclosing branch is thrown away, and this one with it.
    s.cold_attempt->cancel();
    s.cold_attempt->result();
    stop_awaiting();
    return;
  }
  core::PlanResult cold = s.cold_attempt->result();
  stop_awaiting();
  const double wall = wall_seconds() - a.w0;
  if (!cold.usable()) {
    // Kept: it takes w's place, with w's held rows, then the interval's record, then its own.
    a.interval_iterations += cold.iterations;
    if (cold.stopped_at_gate) ++b.planes[i].summary.retries_gated;
    std::vector<HeldRow> own = std::move(b.held);
    b.held = std::move(w.held);
    b.branch = w.branch;
    record(b, i, q.t, a, wall);
    for (HeldRow& row : own) emit(b, row.table, std::move(row.values));
    if (!b.branch) run_.flush();
    w = std::move(b);
    *k = kb;
    *from = fb;
    return;
  }
  // The cold retry has the plan: back to the interval, as if no branch had flown.
  ++rolled_back_;
  std::size_t at = 0;
  for (PlaneSolvers& o : solvers_) {
    o.optimizer->set_multipliers(saved[at++]);
    if (o.retry_optimizer) o.retry_optimizer->set_multipliers(saved[at++]);
  }
  // As if the cold attempt had run on the warm optimizer and nothing after it.
  s.optimizer->set_multipliers(s.cold_optimizer->multipliers());
  if (q.kept) s.retry_optimizer->set_multipliers(*q.kept);
  Attempts c = std::move(q.a);
  c.r = std::move(cold);
  c.interval_iterations += c.r.iterations;
  ++c.attempts;
  ++w.planes[i].summary.retries;
  share(w, i, q.t, &c);
  record(w, i, q.t, c, wall);
  finish_cycle(w, i, q.t, q.out);
  *k = q.k;
  *from = i + 1;
}

}  // namespace

SimResult run_simulation(const SimConfig& config) {
  config.validate();
  Flight flight(config);
  return flight.fly();
}

}  // namespace wingswarm::sim

namespace wingswarm::sim {

bool paper_distances(const std::string& scenario, int planes, double* min_distance,
                     double* mean_closest_pair) {
  if (scenario == "box" && planes == 3) {
    *min_distance = 0.5967;
    *mean_closest_pair = 2.4498;
  } else if (scenario == "search" && planes == 3) {
    *min_distance = 0.2984;
    *mean_closest_pair = 2.2705;
  } else if (scenario == "box" && planes == 4) {
    *min_distance = 0.5567;
    *mean_closest_pair = 1.8259;
  } else {
    return false;
  }
  return true;
}

namespace {
std::string paper_text(double value, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, " (paper %.*f)", digits, value);
  return buf;
}
}  // namespace

std::string summary_text(const SimConfig& config, const SimResult& r) {
  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line, "%s, %d plane(s), %.1f s virtual, seed %llu, loss %.2f\n",
                config.scenario.name.c_str(), config.scenario.planes, r.duration,
                static_cast<unsigned long long>(config.seed), config.messages.loss);
  o << line;
  o << "  plane  track<rho  err mean/max m  plans ok/fail/late  fallback  solve ms mean/max  "
       "iters  overruns  alt/fence viol\n";
  for (const PlaneSummary& p : r.planes) {
    std::snprintf(line, sizeof line,
                  "  %5u  %8.1f%%  %6.3f / %5.3f  %7llu/%llu/%llu  %8llu  %8.1f / %6.1f  %5.1f  "
                  "%8llu  %6llu/%llu\n",
                  p.id, 100.0 * p.tracking_fraction(), p.tracking_error_mean, p.tracking_error_max,
                  static_cast<unsigned long long>(p.controller.accepted),
                  static_cast<unsigned long long>(p.controller.failed),
                  static_cast<unsigned long long>(p.controller.late),
                  static_cast<unsigned long long>(p.controller.fallback_cycles),
                  1e3 * p.solve_wall_mean, 1e3 * p.solve_wall_max, p.iterations_mean,
                  static_cast<unsigned long long>(p.overruns),
                  static_cast<unsigned long long>(p.altitude_violations),
                  static_cast<unsigned long long>(p.geofence_violations));
    o << line;
  }
  std::snprintf(line, sizeof line, "  tracking errors under rho = %.2f m: %.1f %% (paper: 93 %%)\n",
                config.tracking_threshold, 100.0 * r.tracking_fraction());
  o << line;
  if (config.scenario.planes > 1) {
    double pm = 0, pa = 0;
    const bool has = paper_distances(config.scenario.name, config.scenario.planes, &pm, &pa);
    std::snprintf(line, sizeof line,
                  "  minimum distance %.3f m%s, average closest-pair distance %.3f m%s\n",
                  r.min_distance, has ? paper_text(pm, 3).c_str() : "", r.mean_closest_pair,
                  has ? paper_text(pa, 2).c_str() : "");
    o << line;
    std::snprintf(line, sizeof line,
                  "  collisions %llu (airframe parts), closest gap %.3f m; hull contacts %llu "
                  "(airframe boxes), closest box gap %.3f m; pair crossings within 1 m %llu\n",
                  static_cast<unsigned long long>(r.collisions), r.min_part_distance,
                  static_cast<unsigned long long>(r.hull_contacts), r.min_box_distance,
                  static_cast<unsigned long long>(r.pair_crossings));
    o << line;
  }
  std::snprintf(line, sizeof line,
                "  altitude violations %llu, geofence violations %llu, solver overruns (> T) "
                "%llu\n  wall time %.1f s, real-time factor %.2f (CPU time %.1f s, all threads; %llu "
                "branches flown ahead of a cold retry, %llu thrown away)\n",
                static_cast<unsigned long long>(r.altitude_violations()),
                static_cast<unsigned long long>(r.geofence_violations()),
                static_cast<unsigned long long>(r.overruns()), r.wall_time, r.real_time_factor(),
                r.cpu_time, static_cast<unsigned long long>(r.speculations),
                static_cast<unsigned long long>(r.speculations_rolled_back));
  o << line;
  return o.str();
}

std::string summary_yaml(const SimConfig& config, const SimResult& r) {
  std::ostringstream o;
  o.precision(8);
  o << "scenario: " << config.scenario.name << "\nplanes: " << config.scenario.planes
    << "\nseed: " << config.seed << "\nduration: " << r.duration << "\nwall_time: " << r.wall_time
    << "\nreal_time_factor: " << r.real_time_factor() << "\ncpu_time: " << r.cpu_time
    << "\nspeculations: " << r.speculations
    << "\nspeculations_rolled_back: " << r.speculations_rolled_back
    << "\ntracking_fraction: " << r.tracking_fraction()
    << "\nmin_distance: " << (std::isfinite(r.min_distance) ? r.min_distance : -1.0)
    << "\nmean_closest_pair: " << r.mean_closest_pair
    << "\nmin_box_distance: " << (std::isfinite(r.min_box_distance) ? r.min_box_distance : -1.0)
    << "\nmin_part_distance: "
    << (std::isfinite(r.min_part_distance) ? r.min_part_distance : -1.0)
    << "\ncollisions: " << r.collisions << "\nhull_contacts: " << r.hull_contacts
    << "\npair_crossings: " << r.pair_crossings
    << "\naltitude_violations: " << r.altitude_violations()
    << "\ngeofence_violations: " << r.geofence_violations() << "\noverruns: " << r.overruns()
    << "\nplanes_detail:\n";
  for (const PlaneSummary& p : r.planes) {
    o << "  - id: " << p.id << "\n    tracking_fraction: " << p.tracking_fraction()
      << "\n    tracking_error_mean: " << p.tracking_error_mean
      << "\n    tracking_error_max: " << p.tracking_error_max
      << "\n    plans_accepted: " << p.controller.accepted
      << "\n    plans_failed: " << p.controller.failed << "\n    plans_late: " << p.controller.late
      << "\n    fallback_cycles: " << p.controller.fallback_cycles
      << "\n    saturated_cycles: " << p.controller.saturated_cycles
      << "\n    goals_moved: " << p.controller.goals_moved
      << "\n    activation_time: " << p.controller.activation_time
      << "\n    solves: " << p.solves << "\n    solve_wall_mean: " << p.solve_wall_mean
      << "\n    solve_wall_max: " << p.solve_wall_max << "\n    iterations_mean: " << p.iterations_mean
      << "\n    overruns: " << p.overruns << "\n    retries: " << p.retries
      << "\n    retries_gated: " << p.retries_gated
      << "\n    separation_retries: " << p.separation_retries
      << "\n    separation_rescues: " << p.separation_rescues
      << "\n    republished: " << p.republished << "\n    fallback_plans: " << p.fallback_plans << "\n    altitude_violations: " << p.altitude_violations
      << "\n    geofence_violations: " << p.geofence_violations
      << "\n    time_outside: " << p.time_outside << "\n    plans_received: " << p.plans_received
      << "\n    plans_lost: " << p.plans_lost << "\n    plans_held_back: " << p.plans_held_back
      << "\n    plans_rejected: " << p.plans_rejected << "\n";
  }
  return o.str();
}

}  // namespace wingswarm::sim
