#pragma once
// `wingswarm steps`: a single-surface test of one plane, a command source on the bus in place of
// its agent (docs/lab-sim.md, "Axis and sign check"). It publishes that plane's commands at the
// control rate: disarmed for a moment (the RC link arms only after a disarmed input), then level
// trim at cruise speed, then a doublet of each surface in turn (aileron, elevator, rudder):
// `amplitude` on top of trim for `hold`, minus it for `hold` (which undoes most of the first
// step's motion), trim for `rest`; then trim until stopped. The response to a step is the change
// of its axis' rate over the first half. Every command goes into a CSV (t, surface, ...).

#include <atomic>
#include <cstdio>
#include <string>
#include <vector>

#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/swarm_types.hpp"

namespace wingswarm::analysis {

/// Which surface a step moves (0: none, trim).
enum class StepSurface : int { kNone = 0, kAileron = 1, kElevator = 2, kRudder = 3 };

struct SurfaceStepSettings {
  /// Disarmed commands first [s]: the RC link arms only after a disarmed input, and the
  /// gateway must have discovered this writer by then.
  double disarmed = 2.0;
  double settle = 1.0;     ///< then trim, armed [s]
  double amplitude = 0.1;  ///< each step, on top of trim [rad]
  double hold = 0.3;       ///< how long each half of a doublet lasts [s]
  double rest = 0.6;       ///< trim after each doublet [s]
  double rate = 50.0;      ///< commands per second [Hz]
  /// @throws std::invalid_argument naming the setting if out of range.
  void validate() const;
};

/// One command of the sequence, `t` seconds after its start.
struct StepCommand {
  StepSurface surface = StepSurface::kNone;
  core::ActuatorCommand command;
};

/// The sequence's command at time t after its start, around the trim `trim` (its deflections
/// and throttle; armed as the sequence says).
StepCommand step_command(const SurfaceStepSettings& s, const core::ActuatorCommand& trim, double t);
/// When the doublet of `surface` starts, after the sequence's start [s].
double step_start(const SurfaceStepSettings& s, StepSurface surface);
/// Level trim at the cruise speed of `config` (its aircraft, nominal). @throws if it fails.
core::ActuatorCommand cruise_trim(const agent::SwarmConfig& config);

struct SurfaceStepOptions {
  int plane = 1;
  int domain = 0;
  std::string profile = "wingswarm.default";
  double epoch = 0.0;       ///< swarm time = system clock - epoch [s]
  std::string config_file;  ///< the swarm's scenario file (aircraft, cruise speed)
  std::string out_csv;      ///< every command sent; empty: none
  SurfaceStepSettings steps;
};

/// Publishes the sequence until `stop`. Returns the exit code.
int run_surface_steps(const SurfaceStepOptions& options, std::FILE* log,
                      const std::atomic<bool>& stop);

}  // namespace wingswarm::analysis
