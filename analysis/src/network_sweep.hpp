#pragma once
// `wingswarm netsweep`: distributed flights in a network lab (`wingswarm fly --hosts netns`)
// over a grid of injected loss, on plan traffic and then on state traffic, for each scenario and
// seed; one row per flight (collisions, minimum distance, peers' plan age, injected against
// measured loss, fallbacks, deadline misses, failsafe cycles, planes down) in sweep.csv, and the
// same grid summed over seeds in sweep.md. Each flight's run folder stays in
// OUT/<traffic>-<loss>-<scenario>-s<seed>/.

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace wingswarm::analysis {

struct SweepOptions {
  std::vector<double> losses = {0.0, 0.1, 0.3, 0.5};
  std::vector<std::string> traffic = {"plan", "state"};  ///< network.loss_<traffic>
  std::vector<std::string> scenarios = {"box", "search"};
  std::uint64_t seed_from = 1, seed_to = 3;
  int planes = 3;
  double duration = 60.0;  ///< [s] per flight
  int domain = 0;
  std::string out_dir;
  std::vector<std::string> sets;  ///< more KEY=VALUE for every flight
  bool progress = true;
};

/// Flies the grid (skipping flights whose folder already holds a summary, so an interrupted
/// sweep resumes) and writes OUT/sweep.csv and OUT/sweep.md; returns the Markdown table.
/// @throws std::exception for bad options or a lab that cannot be made.
std::string run_network_sweep(const SweepOptions& options, const std::atomic<bool>& stop);

}  // namespace wingswarm::analysis
