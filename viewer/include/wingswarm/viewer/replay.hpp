#pragma once
// Replay of a run folder (docs/run-folder.md), one-process or distributed: the truth, the plans
// the agents accepted, and each agent's status (status.csv and peer_links.csv of a distributed
// flight; from commands.csv and plans.csv for a one-process run), as frames at any time.

#include <cstddef>
#include <string>
#include <vector>

#include "run_folder_reader.hpp"
#include "wingswarm/viewer/swarm_view.hpp"

namespace wingswarm::viewer {

struct ReplaySettings {
  double trail_seconds = 3.0;         ///< trail length [s]
  double trail_spacing = 1.0 / 15.0;  ///< [s]
  double silent_after = 0.3;          ///< status older than this (swarm time): silent [s]
  std::string aircraft_override;      ///< aircraft file when config.yaml's does not exist here
};

/// A run folder, read once, shown at any time of its span.
class ReplaySwarm {
 public:
  /// Reads the folder. @throws analysis::RunFolderError or analysis::CsvError (what() names the
  /// file), core::ConfigError for a bad config.yaml.
  ReplaySwarm(const std::string& dir, const ReplaySettings& settings);

  Scene scene() const { return scene_; }
  double t_begin() const { return t_begin_; }  ///< first truth sample [s]
  double t_end() const { return t_end_; }      ///< last truth sample [s]
  /// The swarm at swarm time t (held at the ends).
  Frame frame(double t) const;
  /// Whether the folder had its own status table (a distributed flight).
  bool has_status_table() const { return has_status_table_; }

 private:
  struct TimedStatus {
    double t = 0.0;
    AgentStatus status;
  };
  struct Plan {
    double t0 = 0.0;
    std::vector<Eigen::Vector3d> path;
  };
  struct PlaneTrack {
    core::AgentId id = 0;
    std::vector<double> t;
    std::vector<Eigen::Vector3d> p_W, euler_zyx;
    std::vector<Plan> plans;            // by t0
    std::vector<TimedStatus> statuses;  // by t
  };
  void read_status_table(const std::string& dir);
  void derive_statuses(const std::string& dir);
  void read_peer_links(const std::string& dir);

  ReplaySettings settings_;
  Scene scene_;
  double interval_ = 0.2;  // T [s]
  double t_begin_ = 0.0, t_end_ = 0.0;
  bool has_status_table_ = false;
  std::vector<PlaneTrack> planes_;      // by id
  std::vector<std::size_t> plan_base_;  // per plane: plan_id of its first plan - 1
};

/// The replay's clock: where the replay is at a wall time, at a speed, paused or not. Times are
/// arguments (the caller's steady clock [s]).
class ReplayClock {
 public:
  ReplayClock(double t_begin, double t_end, double speed, bool paused, double now);

  double time(double now) const;
  ReplayPosition position(double now) const;
  /// Replay seconds per wall second, (0, 100]. @throws std::invalid_argument outside.
  void set_speed(double speed, double now);
  void set_paused(bool paused, double now);
  /// Jumps to t (clamped to the run's span).
  void seek(double t, double now);

 private:
  double t_begin_, t_end_, speed_;
  bool paused_;
  double anchor_t_, anchor_now_;  // replay time anchor_t_ at wall time anchor_now_
};

}  // namespace wingswarm::viewer
