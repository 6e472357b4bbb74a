#include "world.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/core/metrics.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::sim {
namespace {

using core::InputVector;
using core::StateVector;
using core::ix::kPx;

// Truth dynamics with wind w(t) (W frame): the state's velocity is air-relative, v_a = v_B -
// R' w, for which the flight model's f is exact; the position moves with the air, and a changing
// wind appears as -R' w' in v_a'.
StateVector world_rate(const core::FlightModel& model, const StateVector& x, const InputVector& u,
                       const Eigen::Vector3d& wind, const Eigen::Vector3d& wind_rate) {
  StateVector d = model.f(x, u);
  d.segment<3>(kPx) += wind;
  const Eigen::Matrix3d r_WB = core::rotation_matrix(x.segment<3>(core::ix::kRoll));
  d.segment<3>(core::ix::kVx) -= r_WB.transpose() * wind_rate;
  return d;
}

}  // namespace

core::AircraftParameters perturbed(core::AircraftParameters p, double e, std::mt19937_64& rng) {
  if (e <= 0.0) return p;
  std::uniform_real_distribution<double> u(-e, e);
  p.mass *= 1.0 + u(rng);
  for (int i = 0; i < 3; ++i) p.inertia(i, i) *= 1.0 + u(rng);
  // A rigid body's principal moments obey J_i <= J_j + J_k; the Edge's J_zz is within 3 % of
  // J_xx + J_yy, so independent scaling can break it. Pull the largest back inside.
  for (int i = 0; i < 3; ++i) {
    const double others = p.inertia((i + 1) % 3, (i + 1) % 3) + p.inertia((i + 2) % 3, (i + 2) % 3);
    p.inertia(i, i) = std::min(p.inertia(i, i), 0.999 * others);
  }
  for (core::Surface& s : p.surfaces) s.area_factor *= 1.0 + u(rng);
  p.thrust_b *= 1.0 + u(rng);
  return p;
}

Eigen::Vector3d World::Plane::ground_velocity() const {
  return core::rotation_matrix(x.segment<3>(core::ix::kRoll)) * x.segment<3>(core::ix::kVx) + wind;
}

World::World(const agent::SwarmConfig& config, const core::FlightModel& nominal, RunFolder* run)
    : config_(config),
      run_(run),
      box_(core::AirframeBox::of(nominal.parameters())),  // the shape's hull
      airframe_(core::AirframeShape::of(nominal.parameters())),
      dt_(config.world.physics_step),
      mocap_every_(static_cast<int>(std::lround(1.0 / (config.world.mocap_rate * dt_)))),
      gust_decay_(std::exp(-dt_ / config.world.gust_time_constant)),
      gust_kick_(config.world.gust_sigma * std::sqrt(1.0 - gust_decay_ * gust_decay_)) {
  const agent::WorldSettings& ws = config.world;
  const core::TrimResult trim = core::trim_level_flight(nominal, config.agent.controller.cruise_speed);
  if (!trim.converged) throw std::invalid_argument("world: no trim at the cruise speed");
  const int n = config.scenario.planes;
  planes_.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    Plane& pl = planes_[static_cast<std::size_t>(i)];
    const agent::PlaneSetup setup = agent::plane_setup(config, nominal, i);
    pl.id = setup.id;
    const Eigen::Vector3d heading(std::cos(setup.yaw), std::sin(setup.yaw), 0.0);
    const auto plane = static_cast<std::uint64_t>(i);
    std::mt19937_64 model_rng = agent::random_stream(config.seed, plane, agent::Purpose::kModel);
    pl.truth_model = std::make_unique<core::FlightModel>(
        perturbed(nominal.parameters(), ws.model_error, model_rng));
    std::mt19937_64 launch_rng = agent::random_stream(config.seed, plane, agent::Purpose::kLaunch);
    std::normal_distribution<double> g(0.0, 1.0);
    pl.x = trim.x;
    pl.x.segment<3>(kPx) = setup.p_launch - ws.launch_lead * heading;
    for (int a = 0; a < 3; ++a) pl.x(kPx + a) += ws.launch_position_noise * g(launch_rng);
    pl.x(core::ix::kYaw) = setup.yaw;
    for (int a = 0; a < 3; ++a) pl.x(core::ix::kRoll + a) += ws.launch_attitude_noise * g(launch_rng);
    pl.x.segment<3>(core::ix::kVx) *=
        1.0 + ws.launch_speed_noise * g(launch_rng) / config.agent.controller.cruise_speed;
    pl.u = trim.u;
    pl.mocap_rng = agent::random_stream(config.seed, plane, agent::Purpose::kMocap);
    pl.wind_rng = agent::random_stream(config.seed, plane, agent::Purpose::kWind);
    pl.fence.emplace(config.geofence);
  }
  totals_.min_distance = std::numeric_limits<double>::infinity();
  totals_.min_box_distance = std::numeric_limits<double>::infinity();
  totals_.min_part_distance = std::numeric_limits<double>::infinity();
  if (run_ != nullptr) {
    std::vector<std::string> cols = {"t", "plane"};
    for (const auto& c : state_columns("")) cols.push_back(c);
    for (const auto& c : {"vx_W", "vy_W", "vz_W", "wind_x", "wind_y", "wind_z"}) cols.push_back(c);
    run_->open_csv("truth", cols);
    run_->open_csv("distances", {"t", "closest_pair_distance", "plane_a", "plane_b",
                                 "min_box_distance", "min_part_distance"});
    run_->open_csv("events", {"t", "plane", "other", "event", "value"});
  }
}

void World::event(double t, core::AgentId plane, core::AgentId other, Event e, double value) {
  agent::log_event(run_, t, plane, other, e, value);
}

void World::measure(double t) {
  const agent::WorldSettings& ws = config_.world;
  std::normal_distribution<double> g(0.0, 1.0);
  const double frame_dt = mocap_every_ * dt_;
  for (Plane& pl : planes_) {
    const Eigen::Vector3d p_true = pl.x.segment<3>(kPx);
    const Eigen::Matrix3d r_true = core::rotation_matrix(pl.x.segment<3>(core::ix::kRoll));
    Eigen::Vector3d p_m = p_true, noise_att;
    for (int a = 0; a < 3; ++a) p_m(a) += ws.position_noise * g(pl.mocap_rng);
    for (int a = 0; a < 3; ++a) noise_att(a) = ws.attitude_noise * g(pl.mocap_rng);
    Eigen::Matrix3d r_m = r_true;
    if (noise_att.norm() > 0.0) {
      r_m = r_true * Eigen::AngleAxisd(noise_att.norm(), noise_att.normalized()).toRotationMatrix();
    }
    core::MeasuredState& m = pl.mocap.last;
    m.agent_id = pl.id;
    m.stamp = t;
    m.frame_number = pl.mocap.frames++;
    m.p_W = p_m;
    m.euler_zyx = core::euler_from_rotation(r_m);
    if (pl.down) {
      m.quality = core::StateQuality::kTrackingLost;
    } else if (pl.mocap.has_previous) {
      // Velocities by differencing poses over one frame, as the paper's pipeline did.
      m.v_W = (p_m - pl.mocap.p_prev) / frame_dt;
      const Eigen::AngleAxisd d(pl.mocap.r_prev.transpose() * r_m);
      m.w_B = d.axis() * d.angle() / frame_dt;
      m.quality = core::StateQuality::kValid;
    } else {
      m.quality = core::StateQuality::kFirstFrame;
    }
    pl.mocap.p_prev = p_m;
    pl.mocap.r_prev = r_m;
    pl.mocap.has_previous = true;
  }
}

void World::apply(int i, const core::ActuatorCommand& command, double period) {
  Plane& pl = planes_[static_cast<std::size_t>(i)];
  const core::AircraftParameters& tp = pl.truth_model->parameters();
  const double cmd[3] = {command.aileron, command.elevator, command.rudder};
  for (int a = 0; a < 3; ++a) {
    pl.u(a) = std::clamp((cmd[a] - pl.x(core::ix::kAileron + a)) / period, -tp.surface_rate_limit,
                         tp.surface_rate_limit);
  }
  pl.u(core::iu::kThrottle) = std::clamp(command.throttle, 0.0, 1.0);
}

void World::log_truth(int i, double t) {
  if (run_ == nullptr) return;
  const Plane& pl = planes_[static_cast<std::size_t>(i)];
  std::vector<double> row = {t, static_cast<double>(pl.id)};
  for (int k = 0; k < core::kNx; ++k) row.push_back(pl.x(k));
  const Eigen::Vector3d v_W = pl.ground_velocity();
  for (int a = 0; a < 3; ++a) row.push_back(v_W(a));
  for (int a = 0; a < 3; ++a) row.push_back(pl.wind(a));
  run_->row("truth", row);
}

void World::check(double t, bool control_tick) {
  double closest = std::numeric_limits<double>::infinity(), closest_box = closest,
         closest_part = closest;
  int ca = 0, cb = 0;
  const int n = planes();
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const Plane& pa = planes_[static_cast<std::size_t>(a)];
      const Plane& pb = planes_[static_cast<std::size_t>(b)];
      if (pa.down || pb.down) continue;
      const double d = (pa.x.segment<3>(kPx) - pb.x.segment<3>(kPx)).norm();
      if (d < closest) {
        closest = d;
        ca = a;
        cb = b;
      }
      const core::AirframePose qa{pa.x.segment<3>(kPx),
                                  core::rotation_matrix(pa.x.segment<3>(core::ix::kRoll))};
      const core::AirframePose qb{pb.x.segment<3>(kPx),
                                  core::rotation_matrix(pb.x.segment<3>(core::ix::kRoll))};
      // A collision: parts of the two airframes intersect. A hull contact: their bounding boxes
      // do (a near miss unless parts touch too).
      const bool hull_contact = core::airframes_intersect(box_, qa, box_, qb);
      const bool contact = core::airframes_intersect(airframe_, qa, airframe_, qb);
      bool& was_hull = in_hull_contact_[{a, b}];
      if (hull_contact && !was_hull) {
        ++totals_.hull_contacts;
        event(t, pa.id, pb.id, Event::kHullContact, d);
      }
      was_hull = hull_contact;
      bool& was = in_contact_[{a, b}];
      if (contact && !was) {
        ++totals_.collisions;
        event(t, pa.id, pb.id, Event::kCollision, d);
      }
      was = contact;
      bool& crossing = in_crossing_[{a, b}];
      // The rule of core::metrics::pair_crossings, online.
      if (d < core::metrics::kCrossingEnter && !crossing) ++totals_.pair_crossings;
      crossing = d < core::metrics::kCrossingEnter
                     ? true
                     : (d > core::metrics::kCrossingRearm ? false : crossing);
      if (d < 1.5) {
        closest_box = std::min(closest_box, core::airframe_distance(box_, qa, box_, qb));
        closest_part = std::min(closest_part, core::airframe_distance(airframe_, qa, airframe_, qb));
      }
    }
  }
  if (n > 1 && std::isfinite(closest)) {
    totals_.min_distance = std::min(totals_.min_distance, closest);
    totals_.min_box_distance = std::min(totals_.min_box_distance, closest_box);
    totals_.min_part_distance = std::min(totals_.min_part_distance, closest_part);
    if (control_tick) {
      closest_sum_ += closest;
      ++closest_samples_;
      if (run_ != nullptr) {
        run_->row("distances", {t, closest, static_cast<double>(ca + 1), static_cast<double>(cb + 1),
                                std::isfinite(closest_box) ? closest_box : -1.0,
                                std::isfinite(closest_part) ? closest_part : -1.0});
      }
    }
  }
  for (Plane& pl : planes_) {
    if (pl.down) continue;
    pl.fence->update(t, dt_, pl.x.segment<3>(kPx));
    if (pl.fence->altitude_violations() > pl.last_altitude_violations) {
      event(t, pl.id, 0, Event::kAltitudeViolation, pl.x(core::ix::kPz));
      pl.last_altitude_violations = pl.fence->altitude_violations();
    }
    if (pl.fence->horizontal_violations() > pl.last_geofence_violations) {
      event(t, pl.id, 0, Event::kGeofenceViolation, pl.fence->fence().margin(pl.x.segment<3>(kPx)));
      pl.last_geofence_violations = pl.fence->horizontal_violations();
    }
    if (pl.x(core::ix::kPz) <= 0.0) {  // the floor
      pl.down = true;
      event(t, pl.id, 0, Event::kPlaneDown, pl.x(core::ix::kPz));
    }
  }
}

void World::integrate() {
  // RK4, wind linear over the step.
  for (Plane& pl : planes_) {
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Vector3d wind_next = pl.wind;
    for (int a = 0; a < 3; ++a) wind_next(a) = gust_decay_ * pl.wind(a) + gust_kick_ * g(pl.wind_rng);
    if (pl.down) {
      pl.wind = wind_next;
      continue;
    }
    const Eigen::Vector3d w_rate = (wind_next - pl.wind) / dt_;
    const Eigen::Vector3d w_mid = 0.5 * (pl.wind + wind_next);
    const core::FlightModel& m = *pl.truth_model;
    const StateVector k1 = world_rate(m, pl.x, pl.u, pl.wind, w_rate);
    const StateVector k2 = world_rate(m, pl.x + 0.5 * dt_ * k1, pl.u, w_mid, w_rate);
    const StateVector k3 = world_rate(m, pl.x + 0.5 * dt_ * k2, pl.u, w_mid, w_rate);
    const StateVector k4 = world_rate(m, pl.x + dt_ * k3, pl.u, wind_next, w_rate);
    pl.x += dt_ / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    pl.wind = wind_next;
  }
}

WorldTotals World::totals() const {
  WorldTotals t = totals_;
  t.mean_closest_pair = closest_samples_ ? closest_sum_ / closest_samples_ : 0.0;
  return t;
}

}  // namespace wingswarm::sim
