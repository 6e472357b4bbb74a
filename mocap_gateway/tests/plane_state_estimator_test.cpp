// PlaneStateEstimator: differentiation against exact motions, continuous yaw, jump rejection,
// tracking loss, silence and the low-pass.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "plane_state_estimator.hpp"
#include "wingswarm/core/frames.hpp"

namespace wingswarm::mocap {
namespace {

using core::StateQuality;
constexpr double kDt = 0.01;

PoseSample sample_at(std::uint64_t k, const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                     bool tracked = true) {
  PoseSample s;
  s.frame_number = k;
  s.source_time = 50.0 + kDt * static_cast<double>(k);
  s.stamp = 1000.0 + kDt * static_cast<double>(k);
  s.receipt = s.stamp + 0.002;
  s.tracked = tracked;
  s.p_WB = p;
  s.R_WB = R;
  return s;
}

TEST(PlaneStateEstimator, FirstFrameHasPoseButNoVelocity) {
  PlaneStateEstimator e(3, {});
  const auto s = e.update(sample_at(0, {1, 2, 3}, Eigen::Matrix3d::Identity()));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kFirstFrame);
  EXPECT_EQ(s->agent_id, 3u);
  EXPECT_EQ(s->p_W, Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(s->stamp, 1000.0);
  EXPECT_TRUE(s->v_W.isZero());
}

TEST(PlaneStateEstimator, ConstantVelocityIsRecoveredExactly) {
  PlaneStateEstimator e(1, {});
  const Eigen::Vector3d v(4.0, -1.5, 0.5);
  std::optional<core::MeasuredState> s;
  for (std::uint64_t k = 0; k < 20; ++k) {
    s = e.update(sample_at(k, Eigen::Vector3d(1, 2, 3) + v * kDt * static_cast<double>(k),
                           Eigen::Matrix3d::Identity()));
  }
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kValid);
  EXPECT_LT((s->v_W - v).norm(), 1e-9);
  EXPECT_LT(s->w_B.norm(), 1e-12);
  EXPECT_EQ(s->frame_number, 19u);
}

TEST(PlaneStateEstimator, ConstantBodyRateIsRecoveredInTheBodyFrame) {
  // GIVEN a body rotating at a constant w_B from a tilted start: R(t) = R0 exp([w_B] t)
  PlaneStateEstimator e(1, {});
  const Eigen::Vector3d w_B(0.7, -0.4, 1.9);
  const Eigen::Matrix3d R0 = core::rotation_matrix({0.2, -0.1, 2.5});
  std::optional<core::MeasuredState> s;
  for (std::uint64_t k = 0; k < 10; ++k) {
    const double t = kDt * static_cast<double>(k);
    const Eigen::Matrix3d R = R0 * Eigen::AngleAxisd(w_B.norm() * t, w_B.normalized()).toRotationMatrix();
    s = e.update(sample_at(k, Eigen::Vector3d::Zero(), R));
  }
  // THEN the differenced body rate is w_B (in B, not in W)
  ASSERT_TRUE(s);
  EXPECT_LT((s->w_B - w_B).norm(), 1e-9);
}

TEST(PlaneStateEstimator, YawStaysContinuousThroughManyTurns) {
  PlaneStateEstimator e(1, {});
  const double rate = 3.0;  // rad/s: 0.03 rad per frame
  double last_yaw = 0.0;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    const double yaw = rate * kDt * static_cast<double>(k);
    const auto s = e.update(sample_at(k, Eigen::Vector3d::Zero(), core::rotation_matrix({0.1, 0.05, yaw})));
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->euler_zyx.z(), yaw, 1e-9) << k;
    EXPECT_NEAR(s->euler_zyx.x(), 0.1, 1e-9);
    EXPECT_NEAR(s->euler_zyx.y(), 0.05, 1e-9);
    last_yaw = s->euler_zyx.z();
  }
  EXPECT_GT(last_yaw, 4.0 * std::numbers::pi);  // several full turns, no wrap
}

TEST(PlaneStateEstimator, AnImplausibleJumpIsRejectedCountedAndTheTrackKept) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d v(5, 0, 0);
  for (std::uint64_t k = 0; k < 5; ++k) e.update(sample_at(k, v * kDt * static_cast<double>(k), I));
  // WHEN one frame shows the body 2 m away (an identity swap with another body)
  const auto jump = e.update(sample_at(5, Eigen::Vector3d(2.0, 2.0, 0.0), I));
  ASSERT_TRUE(jump);
  EXPECT_EQ(jump->quality, StateQuality::kRejectedJump);
  EXPECT_EQ(e.counters().rejected_jumps, 1u);
  EXPECT_FALSE(jump->valid());
  // THEN the next frame on the true track is valid, differenced against the last good frame
  const auto next = e.update(sample_at(6, v * kDt * 6.0, I));
  ASSERT_TRUE(next);
  EXPECT_EQ(next->quality, StateQuality::kValid);
  EXPECT_LT((next->v_W - v).norm(), 1e-9);
}

TEST(PlaneStateEstimator, AnAttitudeFlipIsRejectedLikeAPositionJump) {
  PlaneStateEstimator e(1, {});
  e.update(sample_at(0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()));
  e.update(sample_at(1, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()));
  const auto s = e.update(sample_at(2, Eigen::Vector3d::Zero(), core::rotation_matrix({0, 0, 2.0})));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kRejectedJump);
}

TEST(PlaneStateEstimator, APersistentJumpIsAcceptedAfterMaxRejections) {
  EstimatorSettings settings;
  settings.max_rejections = 3;
  PlaneStateEstimator e(1, settings);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  e.update(sample_at(0, Eigen::Vector3d::Zero(), I));
  e.update(sample_at(1, Eigen::Vector3d::Zero(), I));
  for (std::uint64_t k = 2; k < 5; ++k) {
    EXPECT_EQ(e.update(sample_at(k, Eigen::Vector3d(5, 5, 5), I))->quality,
              StateQuality::kRejectedJump);
  }
  const auto accepted = e.update(sample_at(5, Eigen::Vector3d(5, 5, 5), I));
  EXPECT_EQ(accepted->quality, StateQuality::kFirstFrame);
  EXPECT_EQ(accepted->p_W, Eigen::Vector3d(5, 5, 5));
  EXPECT_EQ(e.update(sample_at(6, Eigen::Vector3d(5, 5, 5), I))->quality, StateQuality::kValid);
}

TEST(PlaneStateEstimator, TrackingLossIsInvalidAtOnceAndRecoveryStartsWithAFirstFrame) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  e.update(sample_at(0, Eigen::Vector3d::Zero(), I));
  e.update(sample_at(1, Eigen::Vector3d::Zero(), I));
  const auto lost = e.update(sample_at(2, Eigen::Vector3d::Zero(), I, false));
  ASSERT_TRUE(lost);
  EXPECT_EQ(lost->quality, StateQuality::kTrackingLost);
  EXPECT_DOUBLE_EQ(lost->stamp, 1000.02);
  EXPECT_EQ(e.counters().untracked, 1u);
  EXPECT_EQ(e.update(sample_at(3, Eigen::Vector3d::Zero(), I))->quality, StateQuality::kFirstFrame);
  EXPECT_EQ(e.update(sample_at(4, Eigen::Vector3d::Zero(), I))->quality, StateQuality::kValid);
}

TEST(PlaneStateEstimator, ANonRotationIsTreatedAsTrackingLoss) {
  PlaneStateEstimator e(1, {});
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity() * 2.0;
  EXPECT_EQ(e.update(sample_at(0, Eigen::Vector3d::Zero(), bad))->quality,
            StateQuality::kTrackingLost);
  Eigen::Vector3d nan_position(std::nan(""), 0, 0);
  EXPECT_EQ(e.update(sample_at(1, nan_position, Eigen::Matrix3d::Identity()))->quality,
            StateQuality::kTrackingLost);
  EXPECT_EQ(e.counters().malformed, 2u);
}

TEST(PlaneStateEstimator, RepeatedOrReorderedFramesAreDropped) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  e.update(sample_at(5, Eigen::Vector3d::Zero(), I));
  EXPECT_FALSE(e.update(sample_at(5, Eigen::Vector3d::Zero(), I)));
  EXPECT_FALSE(e.update(sample_at(4, Eigen::Vector3d::Zero(), I)));
  EXPECT_EQ(e.counters().out_of_order, 2u);
}

TEST(PlaneStateEstimator, AServerClockRestartStartsANewTrack) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  e.update(sample_at(500, Eigen::Vector3d::Zero(), I));
  e.update(sample_at(501, Eigen::Vector3d::Zero(), I));
  const auto s = e.update(sample_at(0, Eigen::Vector3d::Zero(), I));  // 5 s back in time
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kFirstFrame);
}

TEST(PlaneStateEstimator, ARestartOrClockResetDoesNotLiftThePlausibilityCheck) {
  // GIVEN a plane tracked at the origin
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (std::uint64_t k = 0; k < 5; ++k) ASSERT_TRUE(e.update(sample_at(k, {0, 0, 0}, I)));
  // WHEN the estimator restarts (a new connection) and the next frame, 10 ms later, is 6 m away
  e.restart();
  auto far = sample_at(5, {6, 0, 0}, I);
  // THEN it is rejected: 30 m/s for 10 ms plus one frame gap (0.1 s) allows 3.35 m, not 6
  const auto s = e.update(far);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kRejectedJump);
  EXPECT_EQ(s->p_W, Eigen::Vector3d::Zero()) << "the last accepted pose is kept";
  // The same after a server clock that starts over (a much older time).
  auto reset = sample_at(6, {6, 0, 0}, I);
  reset.source_time = 1.0;
  EXPECT_EQ(e.update(reset)->quality, StateQuality::kRejectedJump);
  // A pose within the bound is a first frame on the new time base.
  auto near = sample_at(7, {0.2, 0, 0}, I);
  near.source_time = 1.01;
  EXPECT_EQ(e.update(near)->quality, StateQuality::kFirstFrame);
}

TEST(PlaneStateEstimator, TheBoundGrowsWithTheTimeSinceTheLastAcceptedPose) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  ASSERT_TRUE(e.update(sample_at(0, {0, 0, 0}, I)));
  e.restart();
  // 1 s later (receipt time) 6 m is plausible at 30 m/s: accepted as a first frame.
  auto later = sample_at(100, {6, 0, 0}, I);
  EXPECT_EQ(e.update(later)->quality, StateQuality::kFirstFrame);
}

TEST(PlaneStateEstimator, SilenceIsReportedOnceThenTheNextFrameRestarts) {
  PlaneStateEstimator e(1, {});
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const auto a = sample_at(0, Eigen::Vector3d::Zero(), I);
  e.update(a);
  e.update(sample_at(1, Eigen::Vector3d::Zero(), I));
  const double last_receipt = sample_at(1, Eigen::Vector3d::Zero(), I).receipt;
  EXPECT_FALSE(e.check_silence(last_receipt + 0.010, 0.015, StateQuality::kTrackingLost));
  const auto s = e.check_silence(last_receipt + 0.016, 0.015, StateQuality::kTrackingLost);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->quality, StateQuality::kTrackingLost);
  EXPECT_DOUBLE_EQ(s->stamp, last_receipt + 0.016);
  EXPECT_FALSE(e.check_silence(last_receipt + 0.030, 0.015, StateQuality::kTrackingLost));
  EXPECT_EQ(e.update(sample_at(9, Eigen::Vector3d::Zero(), I))->quality, StateQuality::kFirstFrame);
}

TEST(PlaneStateEstimator, NoSilenceBeforeTheFirstFrame) {
  PlaneStateEstimator e(1, {});
  EXPECT_FALSE(e.check_silence(1e9, 0.015, StateQuality::kStale));
}

TEST(PlaneStateEstimator, LowPassFollowsAFirstOrderStepResponse) {
  // GIVEN a 5 Hz cutoff and a body at rest that starts moving at constant speed
  EstimatorSettings settings;
  settings.velocity_cutoff = 5.0;
  PlaneStateEstimator e(1, settings);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  e.update(sample_at(0, Eigen::Vector3d::Zero(), I));
  e.update(sample_at(1, Eigen::Vector3d::Zero(), I));  // filter starts at v = 0
  const double v = 2.0;
  const double alpha = kDt / (kDt + 1.0 / (2.0 * std::numbers::pi * 5.0));
  double expected = 0.0;
  for (std::uint64_t k = 2; k < 30; ++k) {
    const auto s = e.update(sample_at(k, Eigen::Vector3d(v * kDt * static_cast<double>(k - 1), 0, 0), I));
    expected += alpha * (v - expected);
    EXPECT_NEAR(s->v_W.x(), expected, 1e-9) << k;
  }
  EXPECT_GT(expected, 0.9 * v);
}

TEST(PlaneStateEstimator, NoiseOnRandomTracksNeverProducesAFalseJump) {
  // Seeded: realistic speeds (< 15 m/s) and 0.5 mm noise are never mistaken for identity swaps.
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 5e-4);
  std::uniform_real_distribution<double> speed(-8.0, 8.0);
  PlaneStateEstimator e(1, {});
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  const Eigen::Vector3d v(speed(rng), speed(rng), speed(rng));
  for (std::uint64_t k = 0; k < 2000; ++k) {
    p += v * kDt;
    const auto s = e.update(sample_at(k, p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)),
                                      Eigen::Matrix3d::Identity()));
    ASSERT_TRUE(s);
    ASSERT_NE(s->quality, StateQuality::kRejectedJump) << k;
  }
  EXPECT_EQ(e.counters().rejected_jumps, 0u);
}

TEST(PlaneStateEstimator, OutOfRangeSettingsAreAClearError) {
  EstimatorSettings s;
  s.max_speed = 0.0;
  try {
    PlaneStateEstimator e(1, s);
    FAIL();
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("max_speed"), std::string::npos);
  }
}

}  // namespace
}  // namespace wingswarm::mocap
