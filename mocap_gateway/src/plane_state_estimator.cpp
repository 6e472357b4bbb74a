#include "plane_state_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "wingswarm/core/frames.hpp"

namespace wingswarm::mocap {

namespace {

void require(bool ok, const char* name, double value) {
  if (!ok) {
    throw std::invalid_argument(std::string("estimator setting ") + name + " out of range: " +
                                std::to_string(value));
  }
}

bool is_rotation(const Eigen::Matrix3d& R) {
  if (!R.allFinite()) return false;
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3 &&
         R.determinant() > 0.0;
}

}  // namespace

PlaneStateEstimator::PlaneStateEstimator(core::AgentId agent_id, const EstimatorSettings& s)
    : agent_id_(agent_id), settings_(s) {
  require(s.max_speed > 0.0, "max_speed", s.max_speed);
  require(s.max_rate > 0.0, "max_rate", s.max_rate);
  require(s.jump_margin >= 0.0, "jump_margin", s.jump_margin);
  require(s.angle_margin >= 0.0, "angle_margin", s.angle_margin);
  require(s.max_rejections >= 0, "max_rejections", s.max_rejections);
  require(s.max_frame_gap > 0.0, "max_frame_gap", s.max_frame_gap);
  require(s.velocity_cutoff >= 0.0, "velocity_cutoff", s.velocity_cutoff);
  last_.agent_id = agent_id;
  last_.quality = core::StateQuality::kStale;
}

core::MeasuredState PlaneStateEstimator::invalid(double stamp, std::uint64_t frame,
                                                 core::StateQuality q) noexcept {
  // Keep the last pose for context, zero the velocities: consumers must not use the sample.
  core::MeasuredState s = last_;
  s.stamp = stamp;
  s.frame_number = frame;
  s.v_W.setZero();
  s.w_B.setZero();
  s.quality = q;
  has_previous_ = false;
  has_filtered_ = false;
  last_ = s;
  return s;
}

std::optional<core::MeasuredState> PlaneStateEstimator::update(const PoseSample& in) noexcept {
  ++counters_.frames;
  if (!std::isfinite(in.source_time) || !std::isfinite(in.stamp)) {
    ++counters_.malformed;
    return std::nullopt;
  }
  if (has_time_ && in.source_time <= last_source_time_) {
    // A little older: a reordered or repeated datagram. Much older: the server restarted its
    // clock, so the new time base starts over.
    if (last_source_time_ - in.source_time <= settings_.max_frame_gap) {
      ++counters_.out_of_order;
      return std::nullopt;
    }
    has_previous_ = false;
  }
  has_time_ = true;
  seen_ = true;
  last_source_time_ = in.source_time;
  last_receipt_ = in.receipt;
  silent_ = false;

  if (!in.tracked) {
    ++counters_.untracked;
    return invalid(in.stamp, in.frame_number, core::StateQuality::kTrackingLost);
  }
  if (!in.p_WB.allFinite() || !is_rotation(in.R_WB)) {
    ++counters_.malformed;
    return invalid(in.stamp, in.frame_number, core::StateQuality::kTrackingLost);
  }

  const double dt = in.source_time - previous_time_;
  const bool differentiable = has_previous_ && dt <= settings_.max_frame_gap;
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();
  // Against the previous frame with the server's dt; without one (a first frame after a
  // restart, a clock reset or a silence) against the last accepted pose, with the receipt time
  // since it plus one frame gap: a restart must not lift the check.
  const Eigen::Matrix3d& R_ref = differentiable ? previous_R_ : anchor_R_;
  const Eigen::Vector3d& p_ref = differentiable ? previous_p_ : anchor_p_;
  const double allowed_dt =
      differentiable ? dt
                     : std::max(0.0, in.receipt - anchor_receipt_) + settings_.max_frame_gap;
  if (differentiable || has_anchor_) {
    // R_prev^T R = exp([w_B] dt) for a constant body rate over the frame.
    const Eigen::AngleAxisd delta(R_ref.transpose() * in.R_WB);
    const double distance = (in.p_WB - p_ref).norm();
    const bool jump =
        distance > settings_.max_speed * allowed_dt + settings_.jump_margin ||
        std::abs(delta.angle()) > settings_.max_rate * allowed_dt + settings_.angle_margin;
    if (jump && rejections_ < settings_.max_rejections) {
      ++rejections_;
      ++counters_.rejected_jumps;
      core::MeasuredState s = last_;
      s.stamp = in.stamp;
      s.frame_number = in.frame_number;
      s.quality = core::StateQuality::kRejectedJump;
      return s;  // keep the previous pose as the reference for the next frame
    }
    if (!jump && differentiable) {
      v_W = (in.p_WB - previous_p_) / dt;
      w_B = delta.axis() * delta.angle() / dt;
    }
  }
  const bool first = !differentiable || rejections_ >= settings_.max_rejections;
  rejections_ = 0;

  if (!first) {
    if (settings_.velocity_cutoff > 0.0 && has_filtered_) {
      const double tau = 1.0 / (2.0 * std::numbers::pi * settings_.velocity_cutoff);
      const double alpha = dt / (dt + tau);
      filtered_v_ += alpha * (v_W - filtered_v_);
      filtered_w_ += alpha * (w_B - filtered_w_);
    } else {
      filtered_v_ = v_W;
      filtered_w_ = w_B;
    }
    has_filtered_ = true;
  } else {
    has_filtered_ = false;
    filtered_v_.setZero();
    filtered_w_.setZero();
  }

  core::MeasuredState s;
  s.agent_id = agent_id_;
  s.stamp = in.stamp;
  s.frame_number = in.frame_number;
  s.p_W = in.p_WB;
  s.euler_zyx = core::euler_from_rotation(in.R_WB);
  if (has_yaw_) s.euler_zyx.z() = core::unwrap_angle(s.euler_zyx.z(), yaw_);
  has_yaw_ = true;
  yaw_ = s.euler_zyx.z();
  s.v_W = filtered_v_;
  s.w_B = filtered_w_;
  s.quality = first ? core::StateQuality::kFirstFrame : core::StateQuality::kValid;

  has_previous_ = true;
  has_anchor_ = true;
  anchor_receipt_ = in.receipt;
  anchor_p_ = in.p_WB;
  anchor_R_ = in.R_WB;
  previous_time_ = in.source_time;
  previous_p_ = in.p_WB;
  previous_R_ = in.R_WB;
  last_ = s;
  return s;
}

std::optional<core::MeasuredState> PlaneStateEstimator::check_silence(
    double now, double timeout, core::StateQuality quality) noexcept {
  if (silent_ || !seen_ || now - last_receipt_ <= timeout) return std::nullopt;
  silent_ = true;
  has_time_ = false;  // after a silence any time base is accepted (the server may have restarted)
  ++counters_.silences;
  return invalid(now, last_.frame_number, quality);
}

}  // namespace wingswarm::mocap
