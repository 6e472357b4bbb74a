#pragma once
// Conversions between DDS messages and core types. Times on the wire are (sec, nanosec) of the
// swarm clock; in core they are double seconds.

#include <wingswarm/msg/Command.h>
#include <wingswarm/msg/State.h>
#include <wingswarm/msg/Time.h>
#include <wingswarm/msg/Trajectory.h>

#include <optional>
#include <string>

#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::dds {

/// Seconds on the swarm clock to a message time (rounded to the nearest nanosecond).
msg::Time to_msg_time(double seconds);
/// A message time to seconds; NaN if nanosec >= 1e9 (malformed).
double from_msg_time(const msg::Time& t);

msg::State to_msg(const core::MeasuredState& s);
/// std::nullopt, with the reason in `why`, if the sample is malformed (non-finite numbers, bad
/// time, unknown quality).
std::optional<core::MeasuredState> from_msg(const msg::State& m, std::string* why = nullptr);

msg::Command to_msg(const core::ActuatorCommand& c);
/// std::nullopt, with the reason, if a value is not finite, the throttle is outside [0, 1] or
/// the mode is unknown.
std::optional<core::ActuatorCommand> from_msg(const msg::Command& m, std::string* why = nullptr);

/// @throws std::invalid_argument if the plan has more than core::kMaxPlanKnots knots.
msg::Trajectory to_msg(const core::SharedPlan& plan);
/// Copies a received plan. Its structure (finite numbers, increasing times) is checked by the
/// trajectory obstacle map, which counts what it rejects.
core::SharedPlan from_msg(const msg::Trajectory& m);

}  // namespace wingswarm::dds
