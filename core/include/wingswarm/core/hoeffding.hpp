#pragma once
// The paper's statistical choice of the collision tube ("Robust rho"): Hoeffding's inequality
// E[X] <= mean + sqrt(-ln(delta / 2) / (2 N)) for the Bernoulli variable X = "a plan's flown path
// left its tube", with delta = 1 - confidence (the paper writes delta = 0.99 for the confidence;
// its numbers follow from delta = 0.01), and its cross-validation on held-out flights.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace wingswarm::core {

/// Trials of one flight (run folder): plans with a complete tube window, and those that left it.
struct FlightTrials {
  std::string name;            ///< e.g. the run folder
  std::uint64_t trials = 0;
  std::uint64_t violations = 0;
};

/// A bound on E[X] from N samples.
struct HoeffdingBound {
  std::uint64_t trials = 0;      ///< N
  std::uint64_t violations = 0;
  double sample_mean = 0.0;      ///< violations / N
  double delta = 0.01;           ///< 1 - confidence
  double bound = 1.0;            ///< sample_mean + sqrt(-ln(delta / 2) / (2 N)), capped at 1

  /// @throws std::invalid_argument unless trials > 0, violations <= trials, delta in (0, 1).
  static HoeffdingBound from(std::uint64_t trials, std::uint64_t violations, double delta = 0.01);
  /// The same from the summed trials of several flights.
  static HoeffdingBound from(const std::vector<FlightTrials>& flights, double delta = 0.01);
};

/// One fold of the cross-validation: bound from some flights, checked on the others.
struct CrossValidationFold {
  std::vector<std::size_t> bound_flights;     ///< indices into the flights given
  std::vector<std::size_t> held_out_flights;
  HoeffdingBound bound;
  std::uint64_t held_out_trials = 0;
  std::uint64_t held_out_violations = 0;
  double held_out_mean = 0.0;                 ///< pooled sample mean of the held-out flights
  std::vector<double> held_out_flight_means;  ///< per held-out flight (0 trials: skipped)
  bool holds = false;                         ///< held_out_mean <= bound.bound
};

/// `folds` random splits (seeded), each holding out `held_out` flights and bounding from the rest.
/// @throws std::invalid_argument unless 1 <= held_out < flights.size() and folds >= 1.
std::vector<CrossValidationFold> cross_validate(const std::vector<FlightTrials>& flights,
                                                std::size_t held_out, int folds,
                                                std::uint64_t seed, double delta = 0.01);

/// One split by a fraction of the flights for the bound (the paper's simulation table: bound from
/// about a fifth of the trials, sample mean of the rest). At least one flight on each side.
CrossValidationFold split_validate(const std::vector<FlightTrials>& flights,
                                   double bound_fraction, std::uint64_t seed,
                                   double delta = 0.01);

}  // namespace wingswarm::core
