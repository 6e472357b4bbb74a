#include "wingswarm/core/airframe_contact.hpp"

#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <memory>

#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::core {
namespace {

fcl::CollisionObjectd make_object(const AirframeBox& box, const AirframePose& pose) {
  auto shape = std::make_shared<fcl::Boxd>(box.length, box.span, box.height);
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = pose.r_WB;
  tf.translation() = pose.p_W;
  return fcl::CollisionObjectd(shape, tf);
}

}  // namespace

AirframeBox AirframeBox::of(const AircraftParameters& aircraft) {
  return {aircraft.length, aircraft.span, aircraft.height};
}

bool airframes_intersect(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b) {
  // Boxes whose circumscribed spheres do not touch cannot intersect: skip FCL for them.
  const double ra = 0.5 * Eigen::Vector3d(box_a.length, box_a.span, box_a.height).norm();
  const double rb = 0.5 * Eigen::Vector3d(box_b.length, box_b.span, box_b.height).norm();
  if ((a.p_W - b.p_W).norm() > ra + rb) return false;
  const fcl::CollisionObjectd oa = make_object(box_a, a);
  const fcl::CollisionObjectd ob = make_object(box_b, b);
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&oa, &ob, request, result);
  return result.isCollision();
}

double airframe_distance(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b) {
  const fcl::CollisionObjectd oa = make_object(box_a, a);
  const fcl::CollisionObjectd ob = make_object(box_b, b);
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  fcl::distance(&oa, &ob, request, result);
  return std::max(0.0, result.min_distance);
}

}  // namespace wingswarm::core
