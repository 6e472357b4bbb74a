#include "wingswarm/core/hoeffding.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

namespace wingswarm::core {
namespace {

/// Expects `f` to throw std::invalid_argument with a message that names `argument`.
void expect_invalid_argument_naming(const std::function<void()>& f, const std::string& argument) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(argument), std::string::npos) << e.what();
    return;
  }
  ADD_FAILURE() << "no std::invalid_argument naming " << argument;
}

/// n flights with seeded random trial counts and rare violations.
std::vector<FlightTrials> random_flights(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::uint64_t> trials(50, 200);
  std::vector<FlightTrials> flights;
  for (std::size_t i = 0; i < n; ++i) {
    FlightTrials f;
    f.name = "flight_" + std::to_string(i);
    f.trials = trials(rng);
    f.violations = f.trials % 7 == 0 ? 2 : (f.trials % 3 == 0 ? 1 : 0);
    flights.push_back(f);
  }
  return flights;
}

TEST(HoeffdingBound, ReproducesThePapersSimulationTable) {
  // 1 plane box: 1 violation in 1031 trials; 3 plane box: 5 in 2997 (delta = 0.01).
  const HoeffdingBound one = HoeffdingBound::from(1031, 1);
  EXPECT_LT(std::abs(one.bound - 0.0517), 5e-5) << one.bound;
  EXPECT_NEAR(one.sample_mean, 1.0 / 1031.0, 1e-15);
  EXPECT_EQ(one.trials, 1031u);
  EXPECT_EQ(one.violations, 1u);
  EXPECT_DOUBLE_EQ(one.delta, 0.01);
  const HoeffdingBound three = HoeffdingBound::from(2997, 5);
  EXPECT_LT(std::abs(three.bound - 0.0314), 5e-5) << three.bound;
}

TEST(HoeffdingBound, EqualsTheClosedFormAndShrinksWithMoreTrials) {
  const HoeffdingBound b = HoeffdingBound::from(400, 3, 0.05);
  EXPECT_NEAR(b.bound, 3.0 / 400.0 + std::sqrt(-std::log(0.025) / 800.0), 1e-15);
  EXPECT_LT(HoeffdingBound::from(4000, 30, 0.05).bound, b.bound);
}

TEST(HoeffdingBound, IsCappedAtOne) {
  EXPECT_DOUBLE_EQ(HoeffdingBound::from(1, 1).bound, 1.0);
  EXPECT_DOUBLE_EQ(HoeffdingBound::from(2, 0).bound, 1.0);  // sqrt(ln(200) / 4) > 1
}

TEST(HoeffdingBound, BadArgumentsThrowNamingTheArgument) {
  expect_invalid_argument_naming([] { HoeffdingBound::from(0, 0); }, "trials");
  expect_invalid_argument_naming([] { HoeffdingBound::from(10, 11); }, "violations");
  for (double delta : {0.0, 1.0, -0.5, 2.0, std::nan("")}) {
    SCOPED_TRACE(delta);
    expect_invalid_argument_naming([delta] { HoeffdingBound::from(10, 1, delta); }, "delta");
  }
  expect_invalid_argument_naming([] { HoeffdingBound::from(std::vector<FlightTrials>{}); },
                                 "trials");
  const std::vector<FlightTrials> bad{{"run_07", 3, 4}};
  expect_invalid_argument_naming([&] { HoeffdingBound::from(bad); }, "run_07");
}

TEST(HoeffdingBound, FromFlightsPoolsTheirTrials) {
  const std::vector<FlightTrials> flights{{"a", 500, 1}, {"b", 300, 0}, {"c", 231, 0}};
  const HoeffdingBound pooled = HoeffdingBound::from(flights);
  const HoeffdingBound direct = HoeffdingBound::from(1031, 1);
  EXPECT_EQ(pooled.trials, 1031u);
  EXPECT_EQ(pooled.violations, 1u);
  EXPECT_DOUBLE_EQ(pooled.bound, direct.bound);
}

TEST(CrossValidate, IsDeterministicForASeed) {
  const std::vector<FlightTrials> flights = random_flights(28, 11);
  const auto a = cross_validate(flights, 1, 20, 42);
  const auto b = cross_validate(flights, 1, 20, 42);
  ASSERT_EQ(a.size(), 20u);
  ASSERT_EQ(b.size(), 20u);
  for (std::size_t f = 0; f < a.size(); ++f) {
    EXPECT_EQ(a[f].bound_flights, b[f].bound_flights);
    EXPECT_EQ(a[f].held_out_flights, b[f].held_out_flights);
    EXPECT_DOUBLE_EQ(a[f].bound.bound, b[f].bound.bound);
  }
  // Different folds of one run do not all hold out the same flight.
  std::set<std::size_t> held;
  for (const auto& fold : a) held.insert(fold.held_out_flights.front());
  EXPECT_GT(held.size(), 1u);
}

TEST(CrossValidate, EveryFoldPartitionsTheFlightsIntoBoundAndHeldOut) {
  const std::vector<FlightTrials> flights = random_flights(28, 5);
  for (std::size_t held_out : {std::size_t{1}, std::size_t{5}, std::size_t{27}}) {
    for (const CrossValidationFold& fold : cross_validate(flights, held_out, 10, 7)) {
      EXPECT_EQ(fold.held_out_flights.size(), held_out);
      EXPECT_EQ(fold.bound_flights.size(), flights.size() - held_out);
      std::set<std::size_t> all(fold.bound_flights.begin(), fold.bound_flights.end());
      all.insert(fold.held_out_flights.begin(), fold.held_out_flights.end());
      ASSERT_EQ(all.size(), flights.size()) << "a flight is on both sides or on none";
      EXPECT_EQ(*all.rbegin(), flights.size() - 1);
    }
  }
}

TEST(CrossValidate, HeldOutMeansArePooledOverTheHeldOutFlights) {
  std::vector<FlightTrials> flights = random_flights(12, 3);
  flights[4].trials = 0;  // a flight without complete windows
  flights[4].violations = 0;
  for (const CrossValidationFold& fold : cross_validate(flights, 4, 15, 99)) {
    std::uint64_t trials = 0, violations = 0, bound_trials = 0, bound_violations = 0;
    std::size_t with_trials = 0;
    for (std::size_t i : fold.held_out_flights) {
      trials += flights[i].trials;
      violations += flights[i].violations;
      with_trials += flights[i].trials > 0 ? 1 : 0;
    }
    for (std::size_t i : fold.bound_flights) {
      bound_trials += flights[i].trials;
      bound_violations += flights[i].violations;
    }
    EXPECT_EQ(fold.held_out_trials, trials);
    EXPECT_EQ(fold.held_out_violations, violations);
    EXPECT_DOUBLE_EQ(fold.held_out_mean,
                     static_cast<double>(violations) / static_cast<double>(trials));
    EXPECT_EQ(fold.held_out_flight_means.size(), with_trials);
    EXPECT_EQ(fold.bound.trials, bound_trials);
    EXPECT_EQ(fold.bound.violations, bound_violations);
    EXPECT_EQ(fold.holds, fold.held_out_mean <= fold.bound.bound);
  }
}

TEST(CrossValidate, BadArgumentsThrowNamingTheArgument) {
  const std::vector<FlightTrials> flights = random_flights(5, 1);
  expect_invalid_argument_naming([&] { cross_validate(flights, 0, 3, 1); }, "held_out");
  expect_invalid_argument_naming([&] { cross_validate(flights, 5, 3, 1); }, "held_out");
  expect_invalid_argument_naming([&] { cross_validate(flights, 1, 0, 1); }, "folds");
}

TEST(SplitValidate, KeepsAtLeastOneFlightOnEachSide) {
  const std::vector<FlightTrials> flights = random_flights(10, 2);
  EXPECT_EQ(split_validate(flights, 0.0, 1).bound_flights.size(), 1u);
  EXPECT_EQ(split_validate(flights, 1.0, 1).held_out_flights.size(), 1u);
  const CrossValidationFold fifth = split_validate(flights, 0.2, 1);
  EXPECT_EQ(fifth.bound_flights.size(), 2u);
  EXPECT_EQ(fifth.held_out_flights.size(), 8u);
  const std::vector<FlightTrials> two(flights.begin(), flights.begin() + 2);
  for (double fraction : {0.0, 0.5, 1.0}) {
    const CrossValidationFold fold = split_validate(two, fraction, 3);
    EXPECT_EQ(fold.bound_flights.size(), 1u);
    EXPECT_EQ(fold.held_out_flights.size(), 1u);
  }
  EXPECT_THROW(split_validate({flights.front()}, 0.5, 1), std::invalid_argument);
  expect_invalid_argument_naming([&] { split_validate(flights, 1.5, 1); }, "bound_fraction");
}

TEST(SplitValidate, IsDeterministicForASeed) {
  const std::vector<FlightTrials> flights = random_flights(28, 8);
  const CrossValidationFold a = split_validate(flights, 0.2, 123);
  const CrossValidationFold b = split_validate(flights, 0.2, 123);
  EXPECT_EQ(a.bound_flights, b.bound_flights);
  EXPECT_DOUBLE_EQ(a.held_out_mean, b.held_out_mean);
}

TEST(OnlineTube, HoldsTheConfiguredRadiusUntilItHasSamplesAndInCalmAir) {
  OnlineTubeSettings st;
  OnlineTube tube(st);
  EXPECT_DOUBLE_EQ(tube.radius(), 0.35);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> calm(0.0, 0.25);  // always inside rho
  for (int i = 0; i < 400; ++i) {
    tube.add(calm(rng));
    EXPECT_DOUBLE_EQ(tube.radius(), 0.35) << i;
  }
  EXPECT_EQ(tube.samples(), st.window);
}

TEST(OnlineTube, GrowsInRoughAirAndShrinksBackWhenItCalms) {
  OnlineTubeSettings st;
  OnlineTube tube(st);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> rough(0.2, 0.8);
  for (int i = 0; i < 150; ++i) tube.add(rough(rng));
  // Window 150, delta 0.01: eps = sqrt(ln 200 / 300) = 0.133, so at most floor(0.067 * 150) =
  // 10 samples above r: r is the window's 140th smallest.
  const double eps = std::sqrt(-std::log(0.005) / 300.0);
  const auto k = static_cast<std::size_t>(std::floor((0.2 - eps) * 150.0));
  EXPECT_EQ(k, 10u);
  EXPECT_GT(tube.radius(), 0.7);
  EXPECT_LT(tube.radius(), 0.8);
  // The promise holds on the window: at most k samples above the radius.
  std::uniform_real_distribution<double> calm(0.0, 0.25);
  for (int i = 0; i < 150; ++i) tube.add(calm(rng));
  EXPECT_DOUBLE_EQ(tube.radius(), 0.35);
}

TEST(OnlineTube, IsCappedAndIgnoresBadSamples) {
  OnlineTubeSettings st;
  st.max_radius = 0.5;
  OnlineTube tube(st);
  for (int i = 0; i < 150; ++i) tube.add(2.0);
  EXPECT_DOUBLE_EQ(tube.radius(), 0.5);
  tube.add(std::nan(""));
  tube.add(-1.0);
  EXPECT_EQ(tube.samples(), 150u);
  st.enabled = false;
  OnlineTube off(st);
  for (int i = 0; i < 150; ++i) off.add(2.0);
  EXPECT_DOUBLE_EQ(off.radius(), 0.35);
  st.min_samples = 151;
  EXPECT_THROW(OnlineTube{st}, std::invalid_argument);
}

}  // namespace
}  // namespace wingswarm::core
