#pragma once
// The planes a gateway tracks: matches each rigid body of the stream to its plane (by NatNet id,
// by name through the model definitions, or by VRPN sender name and sensor), converts its pose
// to the world frame and runs that plane's PlaneStateEstimator. Pure: no sockets, no clock.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "axis_conversion.hpp"
#include "plane_state_estimator.hpp"
#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::mocap {

/// Which rigid body is which plane.
struct PlaneBinding {
  core::AgentId agent_id = 0;
  std::string rigid_body_name;           ///< NatNet model name or VRPN sender; "" if by id
  std::optional<std::int32_t> rigid_body_id;  ///< NatNet streaming id
  std::int32_t sensor = 0;               ///< VRPN sensor index
  Eigen::Vector3d body_rpy_offset = Eigen::Vector3d::Zero();  ///< see AxisConversion [rad]
};

/// One rigid body of one frame as the stream gives it (stream axes M).
struct RigidBodyObservation {
  std::int32_t id = -1;       ///< NatNet id; -1 for VRPN
  std::string_view name;      ///< VRPN sender name; empty for NatNet
  std::int32_t sensor = 0;    ///< VRPN sensor
  bool tracked = true;
  Eigen::Vector3d p_M = Eigen::Vector3d::Zero();  ///< [m]
  Eigen::Quaterniond q_MR = Eigen::Quaterniond::Identity();
  std::uint64_t frame_number = 0;
  double source_time = 0.0;  ///< server frame time [s]
  double stamp = 0.0;        ///< frame time on the swarm clock [s]
  double receipt = 0.0;      ///< swarm time of receipt [s]
};

/// All tracked planes of one gateway.
class PlaneTrackers {
 public:
  /// @throws std::invalid_argument on duplicate agent ids or bindings, or bad settings.
  PlaneTrackers(const std::vector<PlaneBinding>& planes, const AxisConversion& axes,
                const EstimatorSettings& settings);

  /// NatNet model definitions (id -> name): binds planes configured by name to ids.
  void set_rigid_body_names(const std::map<std::int32_t, std::string>& names);

  /// The state of the plane this rigid body is bound to, if any and if publishable.
  std::optional<core::MeasuredState> observe(const RigidBodyObservation& body);

  /// Invalid states for planes silent for longer than `timeout` [s] of receipt time at swarm
  /// time `now` [s]. A plane is kTrackingLost if the stream is alive (`stream_alive`: its
  /// connection open and something received within `timeout`) and has delivered a frame at least
  /// `margin` [s] of the server's time after the plane's last one (or any frame since a restart
  /// the plane has not been seen in); otherwise the whole stream stopped with the plane, and it
  /// is kStale. Server times, not receipt times, tell the two apart: a stream that stops between
  /// the bodies of one frame (VRPN sends each body in its own message) is stale for all of them,
  /// and frames that arrive together after a delay are still frames apart.
  std::vector<core::MeasuredState> check_silence(double now, double timeout, bool stream_alive,
                                                 double margin);

  /// Every plane restarts differentiation (server restarted, new connection).
  void restart();

  std::size_t size() const noexcept { return planes_.size(); }
  const PlaneStateEstimator& estimator(std::size_t i) const { return planes_[i].estimator; }
  /// Frames whose server time was more than max_frame_gap before the stream's latest: the
  /// server's clock started over without a restart notice (the planes' silence is then measured
  /// on the new clock, as after restart()).
  std::uint64_t clock_resets() const noexcept { return clock_resets_; }
  /// Rigid bodies seen that no plane is bound to.
  std::uint64_t unbound_observations() const noexcept { return unbound_; }
  /// Whether plane i (configured by name) has been bound to a NatNet id.
  bool bound(std::size_t i) const { return planes_[i].id.has_value(); }

 private:
  struct Plane {
    PlaneBinding binding;
    std::optional<std::int32_t> id;  // NatNet id, configured or resolved from the name
    Eigen::Matrix3d R_RB;
    PlaneStateEstimator estimator;
    double last_time = -std::numeric_limits<double>::infinity();  // server time, since restart
  };
  Plane* find(const RigidBodyObservation& body);

  AxisConversion axes_;
  double max_frame_gap_;  // EstimatorSettings::max_frame_gap: an older frame is a clock reset
  std::vector<Plane> planes_;
  std::uint64_t unbound_ = 0;
  std::uint64_t clock_resets_ = 0;
  double stream_time_ = -std::numeric_limits<double>::infinity();  // latest frame, since restart
};

}  // namespace wingswarm::mocap
