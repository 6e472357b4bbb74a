#include "demo_flight.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "wingswarm/core/integrator.hpp"
#include "wingswarm/core/trim.hpp"

namespace wingswarm::sim {

namespace {

using core::ix::kPx;
using core::ix::kRoll;
using core::ix::kVx;

Eigen::Vector3d velocity_W(const core::StateVector& x) {
  return core::rotation_matrix(x.segment<3>(kRoll)) * x.segment<3>(kVx);
}

// Flies x under constant u, logging at log_rate; ideal(t) is the trimmed path's position.
template <class Ideal>
SegmentSummary fly(const core::FlightModel& model, const std::string& name, core::StateVector x,
                   const core::InputVector& u, double duration, const DemoSettings& s,
                   double aoa, const std::string& out_dir, Ideal ideal) {
  SegmentSummary summary;
  summary.name = name;
  summary.duration = duration;
  summary.throttle = u(core::iu::kThrottle);
  summary.angle_of_attack = aoa;
  summary.airspeed_start = velocity_W(x).norm();
  const double z0 = x(core::ix::kPz);
  std::ofstream csv;
  if (!out_dir.empty()) {
    summary.csv = out_dir + "/" + name + ".csv";
    csv.open(summary.csv);
    if (!csv) throw std::runtime_error("cannot write " + summary.csv);
    csv << "t,x,y,z,roll,pitch,yaw,aileron,elevator,rudder,thrust,vx_b,vy_b,vz_b,wx,wy,wz,"
           "airspeed,path_error\n";
  }
  const int steps = static_cast<int>(std::round(duration / s.step));
  const int log_every = std::max(1, static_cast<int>(std::round(1.0 / (s.log_rate * s.step))));
  for (int i = 0; i <= steps; ++i) {
    const double t = i * s.step;
    const double err = (x.segment<3>(kPx) - ideal(t)).norm();
    summary.max_path_error = std::max(summary.max_path_error, err);
    if (csv.is_open() && i % log_every == 0) {
      csv << t;
      for (int k = 0; k < core::kNx; ++k) csv << ',' << x(k);
      csv << ',' << velocity_W(x).norm() << ',' << err << '\n';
      csv.flush();  // an interrupted run keeps what it had
    }
    if (i < steps) x = core::rk4_step(model, x, u, s.step);
  }
  if (!x.allFinite()) throw std::runtime_error(name + ": the state diverged");
  summary.airspeed_end = velocity_W(x).norm();
  summary.altitude_change = x(core::ix::kPz) - z0;
  return summary;
}

}  // namespace

std::vector<SegmentSummary> fly_demo(const core::FlightModel& model, const DemoSettings& s,
                                     const std::string& out_dir) {
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  std::vector<SegmentSummary> out;

  const core::TrimResult level = core::trim_level_flight(model, s.airspeed);
  if (!level.converged) throw std::runtime_error("level trim failed: " + level.message);
  core::StateVector x0 = level.x;
  x0(core::ix::kPz) = 3.0;
  const Eigen::Vector3d p0 = x0.segment<3>(kPx);
  const Eigen::Vector3d v0 = velocity_W(x0);
  out.push_back(fly(model, "level", x0, level.u, s.level_duration, s,
                    level.wing_angle_of_attack, out_dir,
                    [&](double t) { return Eigen::Vector3d(p0 + v0 * t); }));

  const core::TrimResult turn = core::trim_level_turn(model, s.airspeed, s.turn_radius);
  if (!turn.converged) throw std::runtime_error("turn trim failed: " + turn.message);
  core::StateVector xt = turn.x;
  xt(core::ix::kPz) = 3.0;
  const Eigen::Vector3d vt = velocity_W(xt);
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(vt).normalized();
  const Eigen::Vector3d centre = xt.segment<3>(kPx) + s.turn_radius * left;
  const double rate = s.airspeed / s.turn_radius;
  const double circle = 2.0 * M_PI * std::abs(s.turn_radius) / s.airspeed;
  out.push_back(fly(model, "turn", xt, turn.u, circle, s, turn.wing_angle_of_attack, out_dir,
                    [&](double t) {
                      const Eigen::Vector3d r0 = xt.segment<3>(kPx) - centre;
                      const double c = std::cos(rate * t), sn = std::sin(rate * t);
                      return Eigen::Vector3d(centre + Eigen::Vector3d(c * r0.x() - sn * r0.y(),
                                                                      sn * r0.x() + c * r0.y(),
                                                                      r0.z()));
                    }));

  // Glide: throttle cut from level trim; the ideal path is level flight (error = height lost).
  out.push_back(fly(model, "glide", x0, core::InputVector::Zero(), s.glide_duration, s,
                    level.wing_angle_of_attack, out_dir,
                    [&](double t) { return Eigen::Vector3d(p0 + v0 * t); }));
  return out;
}

}  // namespace wingswarm::sim
