#pragma once
// What planes exchange, in core's terms: measured states, actuator commands and shared plans.
// The DDS messages of idl/msg carry exactly these (idl/include/wingswarm/dds/conversions.hpp).

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "wingswarm/core/state.hpp"

namespace wingswarm::core {

using AgentId = std::uint32_t;

/// Quality of a state sample (values match msg::StateQuality).
enum class StateQuality : std::uint8_t {
  kValid = 0,
  kTrackingLost = 1,
  kRejectedJump = 2,
  kStale = 3,
  kFirstFrame = 4,
};

/// Mode of a command (values match msg::CommandMode).
enum class CommandMode : std::uint8_t {
  kPassive = 0,
  kTracking = 1,
  kFallback = 2,
  kFailsafe = 3,
};

/// A measured rigid-body state, stamped with the time it was true.
struct MeasuredState {
  AgentId agent_id = 0;
  double stamp = 0.0;                                   ///< frame time, swarm clock [s]
  std::uint64_t frame_number = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();        ///< [m]
  Eigen::Vector3d euler_zyx = Eigen::Vector3d::Zero();  ///< roll, pitch, yaw [rad]
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();        ///< [m/s]
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();        ///< [rad/s]
  StateQuality quality = StateQuality::kValid;
  bool valid() const { return quality == StateQuality::kValid; }
};

/// The rigid-body part of the 16-state vector from a measurement; deflections and thrust are
/// taken from `actuators` (they are not measured: the controller integrates them itself).
StateVector to_state_vector(const MeasuredState& s, const StateVector& actuators);
/// A measurement from a 16-state vector (velocity rotated to W).
MeasuredState from_state_vector(AgentId agent_id, double stamp, const StateVector& x);

/// An actuator command for one plane.
struct ActuatorCommand {
  AgentId agent_id = 0;
  double stamp = 0.0;     ///< time the command is for [s]
  double aileron = 0.0;   ///< right-aileron deflection [rad] (left = -right)
  double elevator = 0.0;  ///< [rad]
  double rudder = 0.0;    ///< [rad]
  double throttle = 0.0;  ///< [0, 1]
  bool armed = false;
  CommandMode mode = CommandMode::kPassive;
};

/// One knot of a shared plan.
struct PlanKnot {
  double t = 0.0;                                       ///< [s] since the plan's start
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();        ///< [m]
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();        ///< dp/dt [m/s]
  Eigen::Vector3d euler_zyx = Eigen::Vector3d::Zero();  ///< [rad]
};

/// A plan as peers see it.
struct SharedPlan {
  AgentId agent_id = 0;
  std::uint32_t sequence = 0;
  double stamp = 0.0;        ///< publication time [s]
  double start = 0.0;        ///< swarm time of knot 0 [s]
  double tube_radius = 0.0;  ///< [m]
  std::vector<PlanKnot> knots;
};

/// Largest number of knots one shared plan carries (one datagram on the wire).
inline constexpr std::size_t kMaxPlanKnots = 24;

}  // namespace wingswarm::core
