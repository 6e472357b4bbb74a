#include "plane_trackers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <utility>

namespace wingswarm::mocap {

PlaneTrackers::PlaneTrackers(const std::vector<PlaneBinding>& planes, const AxisConversion& axes,
                             const EstimatorSettings& settings)
    : axes_(axes), max_frame_gap_(settings.max_frame_gap) {
  std::set<core::AgentId> agents;
  std::set<std::pair<std::string, std::int32_t>> names;
  std::set<std::int32_t> ids;
  planes_.reserve(planes.size());
  for (const auto& p : planes) {
    if (!agents.insert(p.agent_id).second) {
      throw std::invalid_argument("agent id " + std::to_string(p.agent_id) + " bound twice");
    }
    if (p.rigid_body_name.empty() && !p.rigid_body_id) {
      throw std::invalid_argument("agent " + std::to_string(p.agent_id) +
                                  " has neither a rigid body name nor an id");
    }
    if (!p.rigid_body_name.empty() && !names.insert({p.rigid_body_name, p.sensor}).second) {
      throw std::invalid_argument("rigid body '" + p.rigid_body_name + "' bound twice");
    }
    if (p.rigid_body_id && !ids.insert(*p.rigid_body_id).second) {
      throw std::invalid_argument("rigid body id " + std::to_string(*p.rigid_body_id) +
                                  " bound twice");
    }
    planes_.push_back(Plane{p, p.rigid_body_id, axes_.body_in_rigid_body(p.body_rpy_offset),
                            PlaneStateEstimator(p.agent_id, settings)});
  }
}

void PlaneTrackers::set_rigid_body_names(const std::map<std::int32_t, std::string>& names) {
  for (auto& plane : planes_) {
    if (plane.binding.rigid_body_name.empty() || plane.binding.rigid_body_id) continue;
    plane.id.reset();
    for (const auto& [id, name] : names) {
      if (name == plane.binding.rigid_body_name) plane.id = id;
    }
  }
}

PlaneTrackers::Plane* PlaneTrackers::find(const RigidBodyObservation& body) {
  for (auto& plane : planes_) {
    if (body.id >= 0) {
      if (plane.id && *plane.id == body.id) return &plane;
    } else if (!body.name.empty() && body.name == plane.binding.rigid_body_name &&
               body.sensor == plane.binding.sensor) {
      return &plane;
    }
  }
  return nullptr;
}

std::optional<core::MeasuredState> PlaneTrackers::observe(const RigidBodyObservation& body) {
  if (std::isfinite(body.source_time)) {
    if (body.source_time < stream_time_ - max_frame_gap_) {
      // Much older than the stream's latest frame: the server's clock started over without a
      // restart notice (the estimators see the same and restart differentiation). No plane has
      // been seen on the new clock yet, so a plane's silence from here on is measured against
      // it, as after restart().
      ++clock_resets_;
      stream_time_ = body.source_time;
      for (auto& plane : planes_) plane.last_time = -std::numeric_limits<double>::infinity();
    } else {
      // A reordered, slightly older datagram does not take the stream's time back.
      stream_time_ = std::max(stream_time_, body.source_time);
    }
  }
  Plane* plane = find(body);
  if (plane == nullptr) {
    ++unbound_;
    return std::nullopt;
  }
  if (std::isfinite(body.source_time)) plane->last_time = body.source_time;
  PoseSample sample;
  sample.frame_number = body.frame_number;
  sample.source_time = body.source_time;
  sample.stamp = body.stamp;
  sample.receipt = body.receipt;
  // An untracked body often comes with a zero quaternion: it is not a rotation.
  sample.tracked = body.tracked && body.q_MR.coeffs().allFinite() && body.q_MR.norm() > 0.5 &&
                   body.q_MR.norm() < 1.5;
  if (sample.tracked) {
    sample.p_WB = axes_.position(body.p_M);
    sample.R_WB = axes_.attitude(body.q_MR, plane->R_RB);
  }
  return plane->estimator.update(sample);
}

std::vector<core::MeasuredState> PlaneTrackers::check_silence(double now, double timeout,
                                                              bool stream_alive, double margin) {
  std::vector<core::MeasuredState> out;
  for (auto& plane : planes_) {
    // -inf - -inf is NaN: nothing since the restart, so nothing went on.
    const bool others_went_on = stream_time_ - plane.last_time >= margin;
    const auto quality = stream_alive && others_went_on ? core::StateQuality::kTrackingLost
                                                        : core::StateQuality::kStale;
    if (auto s = plane.estimator.check_silence(now, timeout, quality)) out.push_back(*s);
  }
  return out;
}

void PlaneTrackers::restart() {
  stream_time_ = -std::numeric_limits<double>::infinity();
  for (auto& plane : planes_) {
    plane.estimator.restart();
    plane.last_time = -std::numeric_limits<double>::infinity();
  }
}

}  // namespace wingswarm::mocap
