#pragma once
// The latency of the whole chain of a lab flight (wingswarm fly --io lab; docs/lab-sim.md), from
// a pose being true to the command it caused reaching the relay, measured from what each stage
// recorded in the run folder, all on the one swarm clock of the machine:
//
//   t_true    the world's time at which the pose was true: the frame (natnet_frames.csv) whose
//             number the mocap gateway's state carries (lab_states.csv: the latest frame of that
//             number sent before the state's receipt; the counter restarts with Motive);
//   t_command the command's stamp: the time it is for (its cycle's, or later by the agent's
//             --command-latency); its estimates.csv row holds the stamp of the state it was
//             computed from, which identifies that state in lab_states.csv;
//   t_relay   the first time after that state's receipt that the relay decoded an MSP frame
//             carrying exactly the command's pulses (relay.csv; the command mapped through the
//             plane's calibration).
//
// latency = t_relay - t_true. Only commands whose pulses differ from the previous command's (and
// from the relay's output just before the command) are matched: otherwise a frame of an earlier,
// equal command could be taken for it. Commands while disarmed are not counted.

#include <cstddef>
#include <string>
#include <vector>

namespace wingswarm::analysis {

/// One command traced through the chain [s, swarm clock].
struct ChainSample {
  int plane = 0;
  double t_true = 0.0;     ///< the pose was true
  double t_state = 0.0;    ///< the mocap gateway's state of it reached the world's recorder
  double t_command = 0.0;  ///< the command's stamp (the time it is for)
  double t_relay = 0.0;    ///< the relay decoded the frame carrying it
  long frame = 0;          ///< NatNet frame number
  double latency() const { return t_relay - t_true; }
};

struct ChainLatency {
  std::vector<ChainSample> samples;
  std::size_t commands = 0;   ///< armed commands seen
  std::size_t changes = 0;    ///< of which changed the pulses (candidates)
  std::size_t unmatched = 0;  ///< candidates whose state or relay frame was not found
  double median = -1.0;       ///< of latency() [s]; -1 without samples
  double p99 = -1.0;
  double max = -1.0;
};

/// Traces every command of a lab run folder (after merge: commands.csv, estimates.csv; and the
/// world's lab.yaml, natnet_frames.csv, lab_states.csv, relay.csv). Writes chain_latency.csv.
/// @throws std::runtime_error naming the file that is missing or malformed.
ChainLatency measure_chain_latency(const std::string& run_dir);

/// The p-quantile (0..1) of v by linear interpolation; NaN if empty.
double quantile(std::vector<double> v, double p);

}  // namespace wingswarm::analysis
