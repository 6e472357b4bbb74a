#pragma once
// What the viewer's page shows at one moment (a Frame) and what stays fixed for a session (the
// Scene), built from DDS samples (LiveSwarm) or a run folder (replay.hpp), written as JSON for
// the page. No DDS, sockets, threads or clock here: times are arguments, so that the model is
// tested without a network and replay and live share one code path from the frame on.

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "wingswarm/core/geofence.hpp"
#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::viewer {

/// What is fixed for a session: the capture volume, the planes and their airframe.
struct Scene {
  std::string source;         ///< "live" or "replay"
  std::string title;          ///< run folder or domain, shown in the page's title
  core::Geofence geofence;    ///< capture area and altitude band [m]
  int planes = 0;             ///< planes of the scenario; 0: unknown (live without --config)
  double tube_radius = 0.35;  ///< rho of the scenario, for planes whose plan carries none [m]
  Eigen::Vector3d airframe = Eigen::Vector3d(0.60, 0.61, 0.15);  ///< length, span, height [m]
  double silent_after = 0.3;  ///< a status older than this marks the agent silent [s]
};

/// What one peer link looks like to an agent (Status.peers).
struct PeerLinkView {
  core::AgentId peer = 0;
  double plan_age = -1.0;  ///< [s]
  double loss = 0.0;       ///< share of the peer's samples lost [-]
  double plan_loss = 0.0;  ///< share of its plans of which no copy arrived [-]; nan: unknown
};

/// An agent's health as its Status message says (or status.csv in a replay).
struct AgentStatus {
  int mode = 0;             ///< CommandMode: 0 passive, 1 active (tracking), 2 fallback, 3 failsafe
  int state_quality = 0;    ///< StateQuality of its last own state
  double solve_time = 0.0;  ///< wall time of the last interval's attempts [s]
  std::uint32_t iterations = 0;
  int solver_result = 5;   ///< SolverResult; 5 not run
  int attempt = 0;         ///< PlanAttempt that gave the plan
  double plan_age = -1.0;  ///< time since the tracked plan started [s]; -1 none
  std::uint64_t solves = 0;
  std::uint64_t deadline_misses = 0;
  std::uint64_t samples_rejected = 0;
  std::uint64_t failsafe_cycles = 0;
  std::uint32_t peers_seen = 0;
  double min_separation = -1.0;  ///< [m]; -1 none
  std::vector<PeerLinkView> peers;
};

/// The RC gateway's link to its PPM relay (RcLinkHealth).
struct RcLinkView {
  int link_state = 0;            ///< RcLinkState: 0 disarmed, 1 armed, 2 hold, 3 failsafe
  double round_trip_time = 0.0;  ///< [s]
  double last_ack_age = 0.0;     ///< [s]
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_acknowledged = 0;
  double age = 0.0;  ///< since this report arrived [s]: a gateway that stopped shows as stale
};

/// One plane in a frame.
struct PlaneView {
  core::AgentId id = 0;
  bool has_state = false;
  double stamp = 0.0;                                   ///< of the state shown [s]
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();        ///< [m]
  Eigen::Vector3d euler_zyx = Eigen::Vector3d::Zero();  ///< roll, pitch, yaw [rad]
  std::vector<Eigen::Vector3d> trail;                   ///< past positions, oldest first [m]
  std::uint64_t plan_id = 0;          ///< changes whenever the plan shown changes; 0: no plan
  std::vector<Eigen::Vector3d> plan;  ///< the current plan's path, start to end [m]
  double tube_radius = 0.0;           ///< the tube the plan promises [m]
  std::optional<AgentStatus> status;
  double status_age = -1.0;  ///< since the newest status arrived (replay: its stamp) [s]; -1 none
  bool silent = true;        ///< no status, or none for Scene::silent_after
  std::optional<RcLinkView> rc;
};

/// The closest pair of planes with a state (a < b; a = 0: fewer than two).
struct ClosestPair {
  core::AgentId a = 0, b = 0;
  double distance = -1.0;  ///< centre to centre [m]
};

/// The replay's position, for the page's controls.
struct ReplayPosition {
  double t_begin = 0.0, t_end = 0.0;  ///< swarm time of the run [s]
  double speed = 1.0;                 ///< replay seconds per wall second
  bool paused = false;
};

/// What the page shows at one moment.
struct Frame {
  double t = 0.0;                 ///< simulation or swarm time [s]; nan before any sample
  std::vector<PlaneView> planes;  ///< by id
  ClosestPair closest;
  std::optional<ReplayPosition> replay;
};

/// The closest pair among planes with a state.
ClosestPair closest_pair(const std::vector<PlaneView>& planes);

/// Positions along a shared plan (the Hermite cubic through knot positions and rates), `per_knot`
/// points per knot interval, from knot 0 to the last knot [m].
std::vector<Eigen::Vector3d> sample_plan(const core::SharedPlan& plan, int per_knot = 3);

/// A trail of positions over the last `seconds` of swarm time, one point per `spacing` at most:
/// bounded whatever the sample rate.
class Trail {
 public:
  Trail(double seconds, double spacing) : seconds_(seconds), spacing_(spacing) {}
  /// One position at swarm time t [s]; a time before the newest kept point restarts the trail.
  void add(double t, const Eigen::Vector3d& p_W);
  std::vector<Eigen::Vector3d> points() const;

 private:
  double seconds_, spacing_;
  std::deque<std::pair<double, Eigen::Vector3d>> points_;
};

/// Settings of the live model.
struct LiveSettings {
  double trail_seconds = 3.0;         ///< trail length [s of swarm time]
  double trail_spacing = 1.0 / 15.0;  ///< [s]
  double silent_after = 0.3;          ///< status older than this (wall clock): silent [s]
  /// Ids above this are dropped (and counted): a stray writer cannot grow the model without bound.
  core::AgentId max_agent_id = 64;
  int planes = 0;  ///< the scenario's planes, shown before their first sample; 0: unknown
};

/// The swarm as the DDS samples describe it. Not thread-safe (LiveSource locks around it);
/// `now` is the caller's wall clock [s], used only for the age of statuses.
class LiveSwarm {
 public:
  explicit LiveSwarm(LiveSettings settings);

  void on_state(const core::MeasuredState& state);
  void on_plan(const core::SharedPlan& plan);
  void on_status(core::AgentId id, const AgentStatus& status, double stamp, double now);
  void on_rc_link(core::AgentId id, const RcLinkView& link, double now);
  /// The lockstep world's clock [s].
  void on_clock(double t);

  Frame frame(double now) const;
  /// Samples dropped for an id that is 0 or above max_agent_id.
  std::uint64_t dropped() const { return dropped_; }

 private:
  struct Agent {
    std::optional<core::MeasuredState> state;
    Trail trail;
    std::optional<core::SharedPlan> plan;
    std::uint64_t plan_id = 0;
    std::vector<Eigen::Vector3d> plan_path;
    std::optional<AgentStatus> status;
    double status_stamp = 0.0, status_received = 0.0;
    std::optional<RcLinkView> rc;
    double rc_received = 0.0;
  };
  Agent* agent(core::AgentId id);

  LiveSettings settings_;
  std::map<core::AgentId, Agent> agents_;
  std::uint64_t plans_seen_ = 0;
  double clock_ = -1.0;   // newest lockstep clock; < 0 none
  double newest_ = -1.0;  // newest state stamp
  std::uint64_t dropped_ = 0;
};

/// The scene as JSON for the page.
std::string scene_json(const Scene& scene);
/// A frame as JSON for the page (one server-sent event).
std::string frame_json(const Frame& frame);

/// Names of the codes, as the page shows them.
const char* mode_name(int mode);
const char* attempt_name(int attempt);
const char* state_quality_name(int quality);
const char* rc_link_name(int state);

}  // namespace wingswarm::viewer
