// The echo clock against a simulated server clock with a known offset and drift, seeded random
// network delays: offset and drift come out, answers to no request are refused, and a server
// clock that starts over is followed.

#include "echo_clock.hpp"

#include <gtest/gtest.h>

#include <random>

namespace wingswarm::mocap {
namespace {

// Server clock at swarm time t: starts at 1000 s when t = 50 s, runs `drift` fast.
double server(double t, double drift) { return 1000.0 + (t - 50.0) * (1.0 + drift); }

TEST(EchoClock, MeasuresOffsetAndDriftOfASlowServerClock) {
  EchoClock clock;
  std::mt19937_64 rng(12);
  std::exponential_distribution<double> delay(1.0 / 0.0004);  // mean 0.4 ms each way
  const double drift = -1e-3;                                 // 1 ms per second slow
  double t = 50.0;
  for (int i = 0; i < 40; ++i, t += 0.5) {
    const std::uint64_t value = clock.request(t);
    const double at_server = t + delay(rng);
    const double back = at_server + delay(rng);
    ASSERT_NE(clock.answer(value, server(at_server, drift), back), EchoVerdict::kUnknown);
  }
  ASSERT_TRUE(clock.ready());
  // offset = t - S(t) grows 1 ms per second: drift() is +1e-3.
  EXPECT_NEAR(clock.drift(), -drift, 5e-5);
  EXPECT_NEAR(clock.offset(t), t - server(t, drift), 3e-4);
  EXPECT_GT(clock.best_round_trip(), 0.0);
}

TEST(EchoClock, AnAnswerToNoRequestIsRefused) {
  EchoClock clock;
  const std::uint64_t value = clock.request(10.0);
  EXPECT_EQ(clock.answer(value + 1, 5.0, 10.001), EchoVerdict::kUnknown);
  EXPECT_EQ(clock.answer(value, 5.0, 10.001), EchoVerdict::kUsed);
  EXPECT_EQ(clock.answer(value, 5.0, 10.002), EchoVerdict::kUnknown) << "answered once";
  EXPECT_EQ(clock.counters().unknown, 2u);
}

TEST(EchoClock, OneOutlierIsIgnoredAndAClockThatStartsOverIsFollowed) {
  EchoClock clock;
  double t = 50.0;
  auto exchange = [&](double server_time) {
    const std::uint64_t v = clock.request(t);
    const EchoVerdict verdict = clock.answer(v, server_time, t + 0.0004);
    t += 0.5;
    return verdict;
  };
  for (int i = 0; i < 5; ++i) exchange(server(t + 0.0002, 0.0));
  EXPECT_EQ(exchange(server(t + 0.0002, 0.0) + 3.0), EchoVerdict::kOutlier);
  const double before = clock.offset(t);
  EXPECT_NEAR(before, t - server(t, 0.0), 1e-6) << "the outlier moved nothing";
  EXPECT_EQ(exchange(server(t + 0.0002, 0.0)), EchoVerdict::kUsed);
  // The server's clock starts over at 0.
  EXPECT_EQ(exchange(t - 40.0), EchoVerdict::kOutlier);
  EXPECT_EQ(exchange(t - 40.0), EchoVerdict::kOutlier);
  EXPECT_EQ(exchange(t - 40.0), EchoVerdict::kRestart);
  EXPECT_NEAR(clock.offset(t), 40.0 + 0.0002, 1e-3);
}

}  // namespace
}  // namespace wingswarm::mocap
