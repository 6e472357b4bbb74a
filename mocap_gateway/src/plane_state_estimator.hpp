#pragma once
// One plane's state from its stream of rigid-body poses, as in the paper: velocities by
// differencing consecutive frames, with an optional first-order low-pass. Pure algorithm: no
// sockets, no clock (every time is an argument), so it runs the same on recorded data.
//
// Frames: poses arrive already in the world frame W (axis_conversion.hpp); v_W is the velocity
// of the body origin in W, w_B the angular velocity of B relative to W expressed in B
// (core/frames.hpp). Times: `source_time` is the server's frame time (differences give dt),
// `stamp` the same instant on the swarm clock, `receipt` the swarm time the packet arrived.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <optional>

#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::mocap {

/// Settings of a PlaneStateEstimator (defaults suit small planes at up to 15 m/s).
struct EstimatorSettings {
  double max_speed = 30.0;      ///< fastest plausible speed; faster pose jumps are rejected [m/s]
  double max_rate = 30.0;       ///< fastest plausible rotation rate [rad/s]
  double jump_margin = 0.05;    ///< position allowance beyond max_speed * dt (noise) [m]
  double angle_margin = 0.1;    ///< angle allowance beyond max_rate * dt [rad]
  int max_rejections = 10;      ///< consecutive rejected frames after which a pose is accepted
  double max_frame_gap = 0.1;   ///< a longer gap restarts differentiation [s]
  double velocity_cutoff = 0.0; ///< low-pass cutoff on v_W and w_B; 0 disables it [Hz]
};

/// One rigid-body pose of one frame, already converted to W.
struct PoseSample {
  std::uint64_t frame_number = 0;
  double source_time = 0.0;  ///< server frame time [s]; only differences matter
  double stamp = 0.0;        ///< the frame's time on the swarm clock [s]
  double receipt = 0.0;      ///< swarm time of receipt [s]
  bool tracked = true;       ///< the source says the body is tracked
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();      ///< [m]
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();  ///< attitude of B in W
};

/// Counts of what the estimator rejected.
struct EstimatorCounters {
  std::uint64_t frames = 0;            ///< samples given to update()
  std::uint64_t rejected_jumps = 0;    ///< implausible jumps (identity swaps, corruption)
  std::uint64_t out_of_order = 0;      ///< samples not newer than the last one (dropped)
  std::uint64_t untracked = 0;         ///< samples the source marked untracked
  std::uint64_t malformed = 0;         ///< non-finite or non-rotation poses
  std::uint64_t silences = 0;          ///< times the body went silent
};

/// Turns one plane's poses into MeasuredState samples.
class PlaneStateEstimator {
 public:
  /// @throws std::invalid_argument naming the setting if a setting is out of range.
  PlaneStateEstimator(core::AgentId agent_id, const EstimatorSettings& settings);

  /// The state for one frame, or std::nullopt for a sample that must not be published
  /// (not newer than the previous one). Never throws.
  std::optional<core::MeasuredState> update(const PoseSample& sample) noexcept;

  /// If no sample arrived for longer than `timeout` [s] before swarm time `now` [s], returns
  /// (once per silence) an invalid state stamped `now` with quality `quality`; the next sample
  /// then restarts differentiation.
  std::optional<core::MeasuredState> check_silence(double now, double timeout,
                                                   core::StateQuality quality) noexcept;

  /// Forgets the previous frame (e.g. after a server restart): the next sample is a first frame.
  /// The last accepted pose stays the reference of the plausibility check, whose bound grows
  /// with the receipt time since it (max_speed, max_rate): no restart lets any pose through.
  void restart() noexcept {
    has_previous_ = false;
    has_time_ = false;
  }

  const EstimatorCounters& counters() const noexcept { return counters_; }
  core::AgentId agent_id() const noexcept { return agent_id_; }
  /// The last state returned (zero before the first).
  const core::MeasuredState& last() const noexcept { return last_; }

 private:
  core::MeasuredState invalid(double stamp, std::uint64_t frame, core::StateQuality q) noexcept;

  core::AgentId agent_id_;
  EstimatorSettings settings_;
  EstimatorCounters counters_;
  core::MeasuredState last_;

  bool has_previous_ = false;       // previous accepted pose usable for differencing
  bool has_time_ = false;           // last_source_time_ is a valid reference for ordering
  bool seen_ = false;               // some sample has been received
  double last_source_time_ = 0.0;   // of the last sample seen
  double last_receipt_ = 0.0;       // of the last sample seen
  bool silent_ = false;             // silence already reported
  int rejections_ = 0;              // consecutive rejected jumps
  double previous_time_ = 0.0;      // source time of the previous accepted pose [s]
  Eigen::Vector3d previous_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d previous_R_ = Eigen::Matrix3d::Identity();
  bool has_filtered_ = false;
  Eigen::Vector3d filtered_v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d filtered_w_ = Eigen::Vector3d::Zero();
  bool has_anchor_ = false;         // a pose has been accepted (never forgotten)
  double anchor_receipt_ = 0.0;     // receipt time of the last accepted pose [s]
  Eigen::Vector3d anchor_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d anchor_R_ = Eigen::Matrix3d::Identity();
  bool has_yaw_ = false;
  double yaw_ = 0.0;                // continuous yaw of the last output [rad]
};

}  // namespace wingswarm::mocap
