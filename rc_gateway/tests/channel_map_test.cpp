// Calibrated channel mapping: linear through measured points, channel order, clamping to the
// measured throws and to safe pulse ranges, failsafe pulses, and rejected calibrations.

#include "wingswarm/rc/channel_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace wingswarm::rc {
namespace {

Calibration example() {
  Calibration cal;
  ChannelCalibration throttle;
  throttle.function = ChannelFunction::kThrottle;
  throttle.points = {{0.0, 1100.0}, {1.0, 1900.0}};
  ChannelCalibration aileron;
  aileron.function = ChannelFunction::kAileron;
  aileron.points = {{-0.52, 1020.0}, {0.0, 1505.0}, {0.55, 1990.0}};
  ChannelCalibration elevator;  // reversed servo, glide trim
  elevator.function = ChannelFunction::kElevator;
  elevator.points = {{-0.6, 1960.0}, {0.6, 1000.0}};
  elevator.failsafe_value = -0.05;
  ChannelCalibration rudder;
  rudder.function = ChannelFunction::kRudder;
  rudder.points = {{-0.7, 1000.0}, {0.7, 2000.0}};
  rudder.safe_min_us = 1100;
  rudder.safe_max_us = 1900;
  ChannelCalibration arm;
  arm.function = ChannelFunction::kArm;
  ChannelCalibration aux;
  aux.function = ChannelFunction::kConstant;
  aux.constant_us = 1234;
  // Wire order differs from the struct order on purpose: arm first, then rudder ...
  cal.channels = {arm, rudder, throttle, aileron, elevator, aux};
  rudder.points = {{-0.7, 1100.0}, {0.7, 1900.0}};
  cal.channels[1] = rudder;
  return cal;
}

core::ActuatorCommand command(double throttle, double aileron, double elevator, double rudder,
                              bool armed) {
  core::ActuatorCommand c;
  c.throttle = throttle;
  c.aileron = aileron;
  c.elevator = elevator;
  c.rudder = rudder;
  c.armed = armed;
  c.mode = core::CommandMode::kTracking;
  return c;
}

TEST(RcChannelMap, KnownCommandsGiveTheCalibratedPulsesInWireOrder) {
  const ChannelMap map(example());
  ASSERT_EQ(map.count(), 6);
  EXPECT_EQ(map.arm_channel(), 0);
  const auto p = map.map(command(0.5, 0.275, 0.0, 0.35, true));
  ASSERT_TRUE(p);
  EXPECT_EQ((*p)[0], kArmedPulse);
  EXPECT_EQ((*p)[1], 1700);  // rudder: 1100 + (0.35 + 0.7) / 1.4 * 800
  EXPECT_EQ((*p)[2], 1500);  // throttle 0.5 between 1100 and 1900
  EXPECT_EQ((*p)[3], 1748);  // aileron 0.275 rad: 1505 + 0.5 * 485 = 1747.5
  EXPECT_EQ((*p)[4], 1480);  // reversed elevator at 0 rad
  EXPECT_EQ((*p)[5], 1234);  // constant channel
  EXPECT_EQ((*p)[6], 0);     // unused
  EXPECT_EQ(map.map(command(0.0, 0.0, 0.0, 0.0, false))->at(0), kDisarmedPulse);
}

TEST(RcChannelMap, MeasuredPointsMapExactlyAndTheMappingIsLinearBetweenThem) {
  const ChannelMap map(example());
  EXPECT_EQ(map.pulse(3, -0.52), 1020);
  EXPECT_EQ(map.pulse(3, 0.0), 1505);
  EXPECT_EQ(map.pulse(3, 0.55), 1990);
  EXPECT_EQ(map.pulse(3, -0.26), 1263);  // halfway on the negative side: (1020 + 1505) / 2 = 1262.5
  std::mt19937 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const double v = -0.6 + 1.2 * static_cast<double>(rng() % 10001) / 10000.0;
    const double expected = 1960.0 + (v + 0.6) * (1000.0 - 1960.0) / 1.2;
    EXPECT_NEAR(map.pulse(4, v), expected, 0.5 + 1e-9) << v;
  }
}

TEST(RcChannelMap, DeflectionsBeyondTheMeasuredThrowsAreClampedToTheEndPoints) {
  const ChannelMap map(example());
  EXPECT_EQ(map.pulse(3, 3.0), 1990);
  EXPECT_EQ(map.pulse(3, -3.0), 1020);
  EXPECT_EQ(map.pulse(4, 1.0), 1000);
  EXPECT_EQ(map.pulse(2, 1.5), 1900);
}

TEST(RcChannelMap, NoPulseLeavesTheSafeRange) {
  Calibration cal = example();
  cal.channels[1].safe_min_us = 1200;  // tighter than the measured end points allow
  cal.channels[1].points = {{-0.7, 1200.0}, {0.7, 1800.0}};
  const ChannelMap map(cal);
  std::mt19937 rng(2);
  for (int i = 0; i < 2000; ++i) {
    const double v = -5.0 + 10.0 * static_cast<double>(rng() % 100001) / 100000.0;
    const auto p = map.map(command((rng() % 1001) / 1000.0, v, -v, v, (rng() & 1U) != 0));
    ASSERT_TRUE(p);
    for (std::size_t k = 0; k < map.count(); ++k) {
      const auto& c = map.calibration().channels[k];
      ASSERT_GE((*p)[k], c.safe_min_us);
      ASSERT_LE((*p)[k], c.safe_max_us);
    }
  }
}

TEST(RcChannelMap, NonFiniteCommandsAreRefusedRatherThanMapped) {
  const ChannelMap map(example());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(map.map(command(nan, 0, 0, 0, true)));
  EXPECT_FALSE(map.map(command(0, std::numeric_limits<double>::infinity(), 0, 0, true)));
  EXPECT_FALSE(map.map(command(0, 0, nan, 0, true)));
  EXPECT_FALSE(map.map(command(0, 0, 0, nan, true)));
}

TEST(RcChannelMap, FailsafeIsThrottleOffSurfacesAtTheirFailsafeValueAndArmLow) {
  const ChannelMap map(example());
  const auto& f = map.failsafe();
  EXPECT_EQ(f[0], kDisarmedPulse);
  EXPECT_EQ(f[1], 1500);
  EXPECT_EQ(f[2], 1100);
  EXPECT_EQ(f[3], 1505);
  EXPECT_EQ(f[4], 1520);  // glide trim -0.05 rad on the reversed elevator
  EXPECT_EQ(f[5], 1234);
}

void expect_rejected(const Calibration& cal, const std::string& fragment) {
  try {
    ChannelMap map(cal);
    FAIL() << "accepted; expected: " << fragment;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(RcChannelMap, UnusableCalibrationsAreRejectedWithTheChannelAndReason) {
  auto cal = example();
  cal.channels.erase(cal.channels.begin() + 2);
  expect_rejected(cal, "throttle function appears 0 times");
  cal = example();
  cal.channels.push_back(cal.channels[3]);
  expect_rejected(cal, "aileron function appears 2 times");
  cal = example();
  cal.channels[3].points = {{0.1, 1500.0}, {0.0, 1600.0}};
  expect_rejected(cal, "channel 3 (aileron): point values must increase");
  cal = example();
  cal.channels[3].points = {{-0.5, 1000.0}, {0.0, 1600.0}, {0.5, 1400.0}};
  expect_rejected(cal, "monotonic");
  cal = example();
  cal.channels[3].points = {{-0.5, 1000.0}};
  expect_rejected(cal, "1 points, expected 2 or 3");
  cal = example();
  cal.channels[2].failsafe_value = 0.2;
  expect_rejected(cal, "failsafe throttle must be 0");
  cal = example();
  cal.channels[4].failsafe_value = 0.9;
  expect_rejected(cal, "failsafe value must lie inside");
  cal = example();
  cal.channels[1].points = {{-0.7, 1000.0}, {0.7, 2000.0}};  // outside its 1100-1900 safe range
  expect_rejected(cal, "outside the safe range");
  cal = example();
  cal.channels[3].safe_max_us = 2300;
  expect_rejected(cal, "safe range");
  cal = example();
  cal.channels.resize(9, cal.channels[5]);
  expect_rejected(cal, "9 channels");
}

TEST(RcChannelMap, CalibrationYamlRoundTrips) {
  const Calibration cal = example();
  const std::string text = to_yaml(cal);
  const Calibration back = load_calibration(core::ConfigNode::parse(text, "roundtrip.yaml"));
  ASSERT_EQ(back.channels.size(), cal.channels.size());
  for (std::size_t i = 0; i < cal.channels.size(); ++i) {
    EXPECT_EQ(back.channels[i].function, cal.channels[i].function);
    EXPECT_EQ(back.channels[i].safe_min_us, cal.channels[i].safe_min_us);
    EXPECT_EQ(back.channels[i].safe_max_us, cal.channels[i].safe_max_us);
    EXPECT_EQ(back.channels[i].constant_us, cal.channels[i].constant_us);
    EXPECT_DOUBLE_EQ(back.channels[i].failsafe_value, cal.channels[i].failsafe_value);
    ASSERT_EQ(back.channels[i].points.size(), cal.channels[i].points.size());
    for (std::size_t k = 0; k < cal.channels[i].points.size(); ++k) {
      EXPECT_DOUBLE_EQ(back.channels[i].points[k].value, cal.channels[i].points[k].value);
      EXPECT_DOUBLE_EQ(back.channels[i].points[k].pulse_us, cal.channels[i].points[k].pulse_us);
    }
  }
}

TEST(RcChannelMap, BadCalibrationFilesNameTheFileKeyAndValue) {
  auto message = [](const std::string& text) {
    try {
      load_calibration(core::ConfigNode::parse(text, "cal.yaml"));
    } catch (const core::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("channels:\n  - function: flaps\n").find("flaps"), std::string::npos);
  const auto pulse = message(
      "channels:\n  - function: throttle\n    points: [{value: 0, pulse: 2500}, {value: 1, pulse: "
      "1900}]\n");
  EXPECT_NE(pulse.find("cal.yaml"), std::string::npos) << pulse;
  EXPECT_NE(pulse.find("pulse"), std::string::npos) << pulse;
  EXPECT_NE(pulse.find("2500"), std::string::npos) << pulse;
  EXPECT_NE(message("channels:\n  - function: arm\n    trim: 3\n").find("trim"), std::string::npos);
  EXPECT_NE(message("channels:\n  - function: arm\n").find("throttle function appears 0 times"),
            std::string::npos);
}

TEST(RcChannelMap, DefaultLayoutIsThrottleAileronElevatorRudderArm) {
  const ChannelMap map(default_calibration());
  ASSERT_EQ(map.count(), 5);
  const auto& ch = map.calibration().channels;
  EXPECT_EQ(ch[0].function, ChannelFunction::kThrottle);
  EXPECT_EQ(ch[1].function, ChannelFunction::kAileron);
  EXPECT_EQ(ch[2].function, ChannelFunction::kElevator);
  EXPECT_EQ(ch[3].function, ChannelFunction::kRudder);
  EXPECT_EQ(ch[4].function, ChannelFunction::kArm);
  EXPECT_EQ(map.failsafe()[0], 1000);
  EXPECT_EQ(map.failsafe()[2], 1500);
}

TEST(RcChannelMap, TheInverseGivesBackEveryCommandWithinHalfAMicrosecondOfItsChannel) {
  // GIVEN the example calibration (a reversed elevator, a three-point aileron, a clamped rudder)
  const ChannelMap map(example());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5), t(0.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const core::ActuatorCommand c = command(t(rng), u(rng), u(rng), 0.5 * u(rng), k % 2 == 0);
    // WHEN it is mapped to pulses and the pulses back to a command
    const auto pulses = map.map(c);
    ASSERT_TRUE(pulses);
    const core::ActuatorCommand back = map.command(pulses->data());
    // THEN each value is the command's within the value of half a microsecond of its channel
    EXPECT_NEAR(back.throttle, c.throttle, 0.5 / 800.0);
    EXPECT_NEAR(back.aileron, c.aileron, 0.5 * 0.55 / 485.0);
    EXPECT_NEAR(back.elevator, c.elevator, 0.5 * 1.2 / 960.0);
    EXPECT_NEAR(back.rudder, c.rudder, 0.5 * 1.4 / 800.0);
    EXPECT_EQ(back.armed, c.armed);
  }
}

TEST(RcChannelMap, PulsesBeyondTheMeasuredEndPointsInvertToTheEndPoints) {
  const ChannelMap map(example());
  // Channel 4 is the reversed elevator: 1960 us is -0.6 rad, 1000 us is +0.6 rad.
  EXPECT_DOUBLE_EQ(map.value(4, 2100.0), -0.6);
  EXPECT_DOUBLE_EQ(map.value(4, 900.0), 0.6);
  EXPECT_DOUBLE_EQ(map.value(4, 1480.0), 0.0);
  EXPECT_TRUE(std::isnan(map.value(0, 2000.0)));  // the arm channel has no value
}

}  // namespace
}  // namespace wingswarm::rc
