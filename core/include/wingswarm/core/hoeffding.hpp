#pragma once
// The paper's statistical choice of the collision tube ("Robust rho"): Hoeffding's inequality
// E[X] <= mean + sqrt(-ln(delta / 2) / (2 N)) for the Bernoulli variable X = "a plan's flown path
// left its tube", with delta = 1 - confidence (the paper writes delta = 0.99 for the confidence;
// its numbers follow from delta = 0.01), and its cross-validation on held-out flights.

#include <cstddef>
#include <cstdint>
#include <deque>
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

/// How a plane measures its own tube online: the same bound over a sliding window of its own
/// plans, the sample of each plan being how far the plane flew from it during its first replan
/// interval ([0, T], the paper's first window).
struct OnlineTubeSettings {
  bool enabled = true;            ///< false: the tube is min_radius, always
  std::size_t window = 150;       ///< plans remembered (at 0.2 s each, the last 30 s)
  /// Below this many (or while the bound's term alone exceeds violation_rate), min_radius holds.
  std::size_t min_samples = 100;
  double delta = 0.01;            ///< 1 - confidence of the bound
  /// The bound on P(a plan's path leaves its tube) that the radius must keep.
  double violation_rate = 0.2;
  double min_radius = 0.35;       ///< never smaller: the configured rho [m]
  double max_radius = 1.0;        ///< never larger [m]
  /// @throws std::invalid_argument naming the field if inconsistent.
  void validate() const;
};

/// A tube radius from a plane's own recent tracking: the smallest r in [min_radius, max_radius]
/// for which the Hoeffding bound on P(deviation > r) over the window is at most violation_rate
/// (at most floor((violation_rate - eps) N) of the N samples above r, eps the bound's term).
class OnlineTube {
 public:
  explicit OnlineTube(OnlineTubeSettings settings);
  /// One plan's largest deviation over its first interval [m]; non-finite samples are dropped.
  void add(double deviation);
  double radius() const { return radius_; }  ///< [m]
  std::size_t samples() const { return samples_.size(); }
  const OnlineTubeSettings& settings() const { return settings_; }

 private:
  void update_radius();

  OnlineTubeSettings settings_;
  std::deque<double> samples_;
  double radius_;
};

}  // namespace wingswarm::core
