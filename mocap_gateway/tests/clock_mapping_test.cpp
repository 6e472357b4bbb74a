// ServerClockMapping: recovers the clock offset to within the smallest network delay.

#include <gtest/gtest.h>

#include <random>

#include "clock_mapping.hpp"

namespace wingswarm::mocap {
namespace {

TEST(ServerClockMapping, ConvergesToTheOffsetPlusTheSmallestDelay) {
  std::mt19937_64 rng(7);
  std::exponential_distribution<double> delay(1.0 / 0.002);  // mean 2 ms
  ServerClockMapping m;
  const double offset = 1.7e9 - 1234.5;  // swarm clock = server clock + offset
  double smallest = 1e9;
  for (int k = 0; k < 1000; ++k) {
    const double server = 1234.5 + 0.01 * k;
    const double d = 0.0002 + delay(rng);
    smallest = std::min(smallest, d);
    m.update(server, server + offset + d);
  }
  // Within the smallest delay plus the allowed drift creep over 10 s.
  EXPECT_GE(m.offset() - offset, smallest - 1e-9);
  EXPECT_LT(m.offset() - offset, smallest + 1e-4 * 10.0 + 1e-9);
  EXPECT_LT(m.offset() - offset, 0.0015);
}

TEST(ServerClockMapping, FollowsADriftingServerClock) {
  ServerClockMapping m;
  // The server clock runs 50 ppm slow: the offset grows 50 us per second.
  for (int k = 0; k < 6000; ++k) {
    const double swarm = 100.0 + 0.01 * k;
    const double server = (swarm - 100.0) * (1.0 - 5e-5);
    m.update(server, swarm + 0.0005);
  }
  const double expected = 100.0 + 60.0 * 5e-5 + 0.0005;
  EXPECT_NEAR(m.offset(), expected, 1e-4);
}

TEST(ServerClockMapping, AServerRestartResetsTheOffset) {
  ServerClockMapping m;
  m.update(5000.0, 10000.001);
  m.update(5000.01, 10000.011);
  EXPECT_NEAR(m.offset(), 5000.001, 1e-9);
  m.update(1.0, 10001.0015);  // server clock restarted near zero
  EXPECT_NEAR(m.offset(), 5000.001, 0.01) << "one packet could be a corrupted one";
  m.update(1.01, 10001.0115);
  EXPECT_NEAR(m.offset(), 10000.0015, 1e-9);
  EXPECT_NEAR(m.to_swarm(1.1), 10001.1015, 1e-9);
}

TEST(ServerClockMapping, OneCorruptedTransmitTimeDoesNotMoveTheOffset) {
  // GIVEN packets 1 ms after they left, 10 ms apart
  ServerClockMapping m;
  double t = 100.0;
  for (int k = 0; k < 10; ++k, t += 0.01) m.update(t, t + 50.0 + 0.001);
  EXPECT_NEAR(m.offset(), 50.001, 1e-9);
  // WHEN one packet's transmit time reads 6.5 ms late (a flipped byte of its tick count)
  m.update(t + 0.0065, t + 50.001);
  t += 0.01;
  // THEN the offset does not drop with it, nor after the next good packet
  EXPECT_NEAR(m.offset(), 50.001, 1e-6);
  m.update(t, t + 50.001);
  EXPECT_NEAR(m.offset(), 50.001, 1e-6);
}

}  // namespace
}  // namespace wingswarm::mocap
