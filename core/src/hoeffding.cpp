#include "wingswarm/core/hoeffding.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

namespace wingswarm::core {
namespace {

/// Uniform integer in [0, n) by rejection from a 64-bit engine, so that a seed gives the same
/// splits with every standard library (std::uniform_int_distribution is not specified exactly).
std::uint64_t uniform_below(std::mt19937_64& rng, std::uint64_t n) {
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t r = rng();
  while (r >= limit) r = rng();
  return r % n;
}

/// A random permutation of 0..n-1 (Fisher-Yates).
std::vector<std::size_t> permutation(std::size_t n, std::mt19937_64& rng) {
  std::vector<std::size_t> p(n);
  std::iota(p.begin(), p.end(), std::size_t{0});
  for (std::size_t i = n; i > 1; --i) std::swap(p[i - 1], p[uniform_below(rng, i)]);
  return p;
}

/// The fold that bounds from the first `bound_count` flights of `order` and holds out the rest.
CrossValidationFold make_fold(const std::vector<FlightTrials>& flights,
                              const std::vector<std::size_t>& order, std::size_t bound_count,
                              double delta) {
  CrossValidationFold fold;
  fold.bound_flights.assign(order.begin(),
                            order.begin() + static_cast<std::ptrdiff_t>(bound_count));
  fold.held_out_flights.assign(order.begin() + static_cast<std::ptrdiff_t>(bound_count),
                               order.end());
  std::sort(fold.bound_flights.begin(), fold.bound_flights.end());
  std::sort(fold.held_out_flights.begin(), fold.held_out_flights.end());

  std::vector<FlightTrials> bound_set;
  for (std::size_t i : fold.bound_flights) bound_set.push_back(flights[i]);
  fold.bound = HoeffdingBound::from(bound_set, delta);

  for (std::size_t i : fold.held_out_flights) {
    const FlightTrials& f = flights[i];
    fold.held_out_trials += f.trials;
    fold.held_out_violations += f.violations;
    if (f.trials > 0) {
      fold.held_out_flight_means.push_back(static_cast<double>(f.violations) /
                                           static_cast<double>(f.trials));
    }
  }
  if (fold.held_out_trials > 0) {
    fold.held_out_mean =
        static_cast<double>(fold.held_out_violations) / static_cast<double>(fold.held_out_trials);
  }
  fold.holds = fold.held_out_mean <= fold.bound.bound;
  return fold;
}

}  // namespace

HoeffdingBound HoeffdingBound::from(std::uint64_t trials, std::uint64_t violations, double delta) {
  if (trials == 0) throw std::invalid_argument("HoeffdingBound: trials must be > 0");
  if (violations > trials) {
    throw std::invalid_argument("HoeffdingBound: violations (" + std::to_string(violations) +
                                ") must be <= trials (" + std::to_string(trials) + ")");
  }
  if (!(delta > 0.0 && delta < 1.0)) {
    throw std::invalid_argument("HoeffdingBound: delta must be in (0, 1)");
  }
  HoeffdingBound b;
  b.trials = trials;
  b.violations = violations;
  b.delta = delta;
  b.sample_mean = static_cast<double>(violations) / static_cast<double>(trials);
  // The paper's bound, E[X] <= mean + sqrt(-ln(delta / 2) / (2 N)); a probability is at most 1.
  b.bound = std::min(
      1.0, b.sample_mean + std::sqrt(-std::log(0.5 * delta) / (2.0 * static_cast<double>(trials))));
  return b;
}

HoeffdingBound HoeffdingBound::from(const std::vector<FlightTrials>& flights, double delta) {
  std::uint64_t trials = 0, violations = 0;
  for (const FlightTrials& f : flights) {
    if (f.violations > f.trials) {
      throw std::invalid_argument("HoeffdingBound: flight '" + f.name + "' has more violations (" +
                                  std::to_string(f.violations) + ") than trials (" +
                                  std::to_string(f.trials) + ")");
    }
    trials += f.trials;
    violations += f.violations;
  }
  if (trials == 0) throw std::invalid_argument("HoeffdingBound: the flights have no trials");
  return from(trials, violations, delta);
}

std::vector<CrossValidationFold> cross_validate(const std::vector<FlightTrials>& flights,
                                                std::size_t held_out, int folds, std::uint64_t seed,
                                                double delta) {
  if (held_out < 1 || held_out >= flights.size()) {
    throw std::invalid_argument("cross_validate: held_out (" + std::to_string(held_out) +
                                ") must be in [1, " + std::to_string(flights.size()) +
                                ") for that many flights");
  }
  if (folds < 1) throw std::invalid_argument("cross_validate: folds must be >= 1");
  std::mt19937_64 rng(seed);
  std::vector<CrossValidationFold> out;
  out.reserve(static_cast<std::size_t>(folds));
  for (int f = 0; f < folds; ++f) {
    out.push_back(
        make_fold(flights, permutation(flights.size(), rng), flights.size() - held_out, delta));
  }
  return out;
}

CrossValidationFold split_validate(const std::vector<FlightTrials>& flights, double bound_fraction,
                                   std::uint64_t seed, double delta) {
  if (flights.size() < 2) {
    throw std::invalid_argument("split_validate: flights must hold at least 2 flights");
  }
  if (!(bound_fraction >= 0.0 && bound_fraction <= 1.0)) {
    throw std::invalid_argument("split_validate: bound_fraction must be in [0, 1]");
  }
  const auto n = static_cast<double>(flights.size());
  const auto bound_count =
      static_cast<std::size_t>(std::clamp(std::round(bound_fraction * n), 1.0, n - 1.0));
  std::mt19937_64 rng(seed);
  return make_fold(flights, permutation(flights.size(), rng), bound_count, delta);
}

void OnlineTubeSettings::validate() const {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("online tube: " + what);
  };
  if (window < 1) fail("window must be at least 1 plan");
  if (min_samples > window) fail("min_samples must not exceed window");
  if (!(delta > 0.0 && delta < 1.0)) fail("delta must be in (0, 1)");
  if (!(violation_rate > 0.0 && violation_rate < 1.0)) fail("violation_rate must be in (0, 1)");
  if (!(min_radius >= 0.0 && max_radius >= min_radius && std::isfinite(max_radius))) {
    fail("need 0 <= min_radius <= max_radius");
  }
}

OnlineTube::OnlineTube(OnlineTubeSettings settings)
    : settings_(settings), radius_(settings.min_radius) {
  settings_.validate();
}

void OnlineTube::add(double deviation) {
  if (!std::isfinite(deviation) || deviation < 0.0) return;
  samples_.push_back(deviation);
  while (samples_.size() > settings_.window) samples_.pop_front();
  update_radius();
}

void OnlineTube::update_radius() {
  const std::size_t n = samples_.size();
  if (!settings_.enabled || n < std::max<std::size_t>(settings_.min_samples, 1)) {
    radius_ = settings_.min_radius;
    return;
  }
  const double eps = std::sqrt(-std::log(settings_.delta / 2.0) / (2.0 * static_cast<double>(n)));
  const double allowed = settings_.violation_rate - eps;
  if (allowed < 0.0) {  // too few samples for the bound to say anything: the assumption holds
    radius_ = settings_.min_radius;
    return;
  }
  // At most k samples may lie above r: r is the (n - k)-th smallest.
  const auto k = static_cast<std::size_t>(std::floor(allowed * static_cast<double>(n)));
  std::vector<double> sorted(samples_.begin(), samples_.end());
  const std::size_t index = k >= n ? 0 : n - k - 1;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(index),
                   sorted.end());
  const double r = k >= n ? 0.0 : sorted[index];
  radius_ = std::clamp(r, settings_.min_radius, settings_.max_radius);
}

}  // namespace wingswarm::core
