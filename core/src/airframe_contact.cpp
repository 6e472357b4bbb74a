#include "wingswarm/core/airframe_contact.hpp"

#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <limits>
#include <memory>

#include "wingswarm/core/aircraft.hpp"

namespace wingswarm::core {
namespace {

fcl::CollisionObjectd make_object(const AirframeBox& box, const Eigen::Vector3d& centre_W,
                                  const Eigen::Matrix3d& r_WB) {
  auto shape = std::make_shared<fcl::Boxd>(box.length, box.span, box.height);
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = r_WB;
  tf.translation() = centre_W;
  return fcl::CollisionObjectd(shape, tf);
}

bool boxes_intersect(const AirframeBox& box_a, const Eigen::Vector3d& centre_a,
                     const Eigen::Matrix3d& r_a, const AirframeBox& box_b,
                     const Eigen::Vector3d& centre_b, const Eigen::Matrix3d& r_b) {
  // Boxes whose circumscribed spheres do not touch cannot intersect: skip FCL for them.
  if ((centre_a - centre_b).norm() > box_a.circumradius() + box_b.circumradius()) return false;
  const fcl::CollisionObjectd oa = make_object(box_a, centre_a, r_a);
  const fcl::CollisionObjectd ob = make_object(box_b, centre_b, r_b);
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&oa, &ob, request, result);
  return result.isCollision();
}

double boxes_distance(const AirframeBox& box_a, const Eigen::Vector3d& centre_a,
                      const Eigen::Matrix3d& r_a, const AirframeBox& box_b,
                      const Eigen::Vector3d& centre_b, const Eigen::Matrix3d& r_b) {
  const fcl::CollisionObjectd oa = make_object(box_a, centre_a, r_a);
  const fcl::CollisionObjectd ob = make_object(box_b, centre_b, r_b);
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  fcl::distance(&oa, &ob, request, result);
  return std::max(0.0, result.min_distance);
}

}  // namespace

AirframeBox AirframeBox::of(const AircraftParameters& aircraft) {
  return {aircraft.length, aircraft.span, aircraft.height};
}

double AirframeBox::circumradius() const {
  return 0.5 * Eigen::Vector3d(length, span, height).norm();
}

AirframeShape AirframeShape::of(const AircraftParameters& aircraft) {
  AirframeShape shape = box_only(AirframeBox::of(aircraft));
  if (!aircraft.airframe_parts.empty()) {
    shape.parts.clear();
    for (const AirframePart& p : aircraft.airframe_parts) {
      shape.parts.push_back({p.centre_B, AirframeBox{p.size.x(), p.size.y(), p.size.z()}});
    }
  }
  return shape;
}

AirframeShape AirframeShape::box_only(const AirframeBox& box) {
  AirframeShape shape;
  shape.hull = box;
  shape.parts.push_back({Eigen::Vector3d::Zero(), box});
  return shape;
}

double AirframeShape::bounding_radius() const {
  double r = 0.0;
  for (const Part& p : parts) r = std::max(r, p.centre_B.norm() + p.box.circumradius());
  return r;
}

bool airframes_intersect(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b) {
  return boxes_intersect(box_a, a.p_W, a.r_WB, box_b, b.p_W, b.r_WB);
}

double airframe_distance(const AirframeBox& box_a, const AirframePose& a, const AirframeBox& box_b,
                         const AirframePose& b) {
  return boxes_distance(box_a, a.p_W, a.r_WB, box_b, b.p_W, b.r_WB);
}

bool airframes_intersect(const AirframeShape& shape_a, const AirframePose& a,
                         const AirframeShape& shape_b, const AirframePose& b) {
  if ((a.p_W - b.p_W).norm() > shape_a.bounding_radius() + shape_b.bounding_radius()) return false;
  for (const AirframeShape::Part& pa : shape_a.parts) {
    const Eigen::Vector3d ca = a.p_W + a.r_WB * pa.centre_B;
    for (const AirframeShape::Part& pb : shape_b.parts) {
      const Eigen::Vector3d cb = b.p_W + b.r_WB * pb.centre_B;
      if (boxes_intersect(pa.box, ca, a.r_WB, pb.box, cb, b.r_WB)) return true;
    }
  }
  return false;
}

double airframe_distance(const AirframeShape& shape_a, const AirframePose& a,
                         const AirframeShape& shape_b, const AirframePose& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const AirframeShape::Part& pa : shape_a.parts) {
    const Eigen::Vector3d ca = a.p_W + a.r_WB * pa.centre_B;
    for (const AirframeShape::Part& pb : shape_b.parts) {
      const Eigen::Vector3d cb = b.p_W + b.r_WB * pb.centre_B;
      // A lower bound from the parts' spheres: no closer pair can come from these two.
      const double bound =
          (ca - cb).norm() - pa.box.circumradius() - pb.box.circumradius();
      if (bound >= best) continue;
      best = std::min(best, boxes_distance(pa.box, ca, a.r_WB, pb.box, cb, b.r_WB));
      if (best == 0.0) return 0.0;
    }
  }
  return best;
}

}  // namespace wingswarm::core
