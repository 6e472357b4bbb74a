#pragma once
// The agent-side tables of a run folder (docs/run-folder.md): estimates, commands, plans and
// plan_knots, written alike by the one-process simulator and by each agent process.

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "wingswarm/agent/planning_agent.hpp"
#include "wingswarm/agent/run_folder.hpp"
#include "wingswarm/core/receding_horizon_controller.hpp"

namespace wingswarm::agent {

/// Event codes of events.csv (docs/run-folder.md).
enum class Event : int {
  kActivation = 1,
  kCollision = 2,
  kAltitudeViolation = 3,
  kGeofenceViolation = 4,
  kFallback = 5,
  kSolveFailed = 6,
  kOverrun = 7,
  kHullContact = 8,
  kFailsafe = 9,
  kPlaneDown = 10,
};

/// Appends one row to the run folder's events.csv (opened on first use).
void log_event(RunFolder* run, double t, core::AgentId plane, core::AgentId other, Event e,
               double value);

class AgentLog {
 public:
  /// Opens the tables in `run` (null: writes nothing).
  explicit AgentLog(RunFolder* run);
  /// One control cycle: estimate and command; tracking error against truth when known (NaN:
  /// unknown, as in an agent process). Mode changes are events (activation, fallback, failsafe).
  void cycle(double t, core::AgentId id, double stamp, const core::ControlOutput& out,
             double tracking_error);
  /// One interval's outcome and, for a fresh plan, its knots; overruns and failures are events.
  void plan(double t, core::AgentId id, const PlanOutcome& o, bool overrun,
            const Publication& pub);

 private:
  RunFolder* run_;
  std::map<core::AgentId, core::CommandMode> modes_;
};

/// The run folder's state column names with a prefix.
std::vector<std::string> state_columns(const std::string& prefix);

}  // namespace wingswarm::agent
