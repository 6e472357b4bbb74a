#include "wingswarm/dds/conversions.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace wingswarm::dds {

static_assert(static_cast<int>(core::StateQuality::kFirstFrame) == msg::StateQuality::kFirstFrame);
static_assert(static_cast<int>(core::StateQuality::kStale) == msg::StateQuality::kStale);
static_assert(static_cast<int>(core::CommandMode::kFailsafe) == msg::CommandMode::kFailsafe);
static_assert(static_cast<int>(core::CommandMode::kFallback) == msg::CommandMode::kFallback);

namespace {
template <class A>
Eigen::Vector3d vec(const A& a) {
  return {static_cast<double>(a[0]), static_cast<double>(a[1]), static_cast<double>(a[2])};
}
template <class T>
std::array<T, 3> arr(const Eigen::Vector3d& v) {
  return {static_cast<T>(v.x()), static_cast<T>(v.y()), static_cast<T>(v.z())};
}
bool fail(std::string* why, const std::string& what) {
  if (why != nullptr) *why = what;
  return false;
}
}  // namespace

msg::Time to_msg_time(double seconds) {
  msg::Time t;
  const double whole = std::floor(seconds);
  auto nanos = static_cast<long long>(std::llround((seconds - whole) * 1e9));
  auto sec = static_cast<long long>(whole);
  if (nanos >= 1000000000LL) {
    nanos -= 1000000000LL;
    sec += 1;
  }
  t.sec(static_cast<int32_t>(sec));
  t.nanosec(static_cast<uint32_t>(nanos));
  return t;
}

double from_msg_time(const msg::Time& t) {
  if (t.nanosec() >= 1000000000U) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(t.sec()) + 1e-9 * static_cast<double>(t.nanosec());
}

msg::State to_msg(const core::MeasuredState& s) {
  msg::State m;
  m.agent_id(s.agent_id);
  m.stamp(to_msg_time(s.stamp));
  m.frame_number(s.frame_number);
  m.position(arr<double>(s.p_W));
  m.euler_zyx(arr<double>(s.euler_zyx));
  m.velocity_w(arr<double>(s.v_W));
  m.body_rates(arr<double>(s.w_B));
  m.quality(static_cast<uint8_t>(s.quality));
  return m;
}

std::optional<core::MeasuredState> from_msg(const msg::State& m, std::string* why) {
  core::MeasuredState s;
  s.agent_id = m.agent_id();
  s.stamp = from_msg_time(m.stamp());
  s.frame_number = m.frame_number();
  s.p_W = vec(m.position());
  s.euler_zyx = vec(m.euler_zyx());
  s.v_W = vec(m.velocity_w());
  s.w_B = vec(m.body_rates());
  if (!std::isfinite(s.stamp)) {
    fail(why, "state stamp is malformed");
    return std::nullopt;
  }
  if (m.quality() > msg::StateQuality::kFirstFrame) {
    fail(why, "state quality " + std::to_string(m.quality()) + " is unknown");
    return std::nullopt;
  }
  s.quality = static_cast<core::StateQuality>(m.quality());
  if (!(s.p_W.allFinite() && s.euler_zyx.allFinite() && s.v_W.allFinite() && s.w_B.allFinite())) {
    fail(why, "state of agent " + std::to_string(s.agent_id) + " has a non-finite number");
    return std::nullopt;
  }
  return s;
}

msg::Command to_msg(const core::ActuatorCommand& c) {
  msg::Command m;
  m.agent_id(c.agent_id);
  m.stamp(to_msg_time(c.stamp));
  m.aileron(c.aileron);
  m.elevator(c.elevator);
  m.rudder(c.rudder);
  m.throttle(c.throttle);
  m.armed(c.armed);
  m.mode(static_cast<uint8_t>(c.mode));
  return m;
}

std::optional<core::ActuatorCommand> from_msg(const msg::Command& m, std::string* why) {
  core::ActuatorCommand c;
  c.agent_id = m.agent_id();
  c.stamp = from_msg_time(m.stamp());
  c.aileron = m.aileron();
  c.elevator = m.elevator();
  c.rudder = m.rudder();
  c.throttle = m.throttle();
  c.armed = m.armed();
  if (!std::isfinite(c.stamp)) {
    fail(why, "command stamp is malformed");
    return std::nullopt;
  }
  if (!(std::isfinite(c.aileron) && std::isfinite(c.elevator) && std::isfinite(c.rudder) &&
        std::isfinite(c.throttle))) {
    fail(why, "command of agent " + std::to_string(c.agent_id) + " has a non-finite value");
    return std::nullopt;
  }
  if (c.throttle < 0.0 || c.throttle > 1.0) {
    fail(why, "command throttle " + std::to_string(c.throttle) + " is outside [0, 1]");
    return std::nullopt;
  }
  if (m.mode() > msg::CommandMode::kFailsafe) {
    fail(why, "command mode " + std::to_string(m.mode()) + " is unknown");
    return std::nullopt;
  }
  c.mode = static_cast<core::CommandMode>(m.mode());
  return c;
}

msg::Trajectory to_msg(const core::SharedPlan& plan) {
  if (plan.knots.size() > core::kMaxPlanKnots) {
    throw std::invalid_argument("a shared plan carries at most " +
                                std::to_string(core::kMaxPlanKnots) + " knots, not " +
                                std::to_string(plan.knots.size()));
  }
  msg::Trajectory m;
  m.agent_id(plan.agent_id);
  m.stamp(to_msg_time(plan.stamp));
  m.plan_start(to_msg_time(plan.start));
  m.plan_number(plan.sequence);
  m.tube_radius(static_cast<float>(plan.tube_radius));
  std::vector<msg::TrajectoryKnot> knots;
  knots.reserve(plan.knots.size());
  for (const core::PlanKnot& k : plan.knots) {
    msg::TrajectoryKnot mk;
    mk.t(static_cast<float>(k.t));
    mk.position(arr<float>(k.p_W));
    mk.velocity_w(arr<float>(k.v_W));
    mk.euler_zyx(arr<float>(k.euler_zyx));
    knots.push_back(mk);
  }
  m.knots(knots);
  return m;
}

core::SharedPlan from_msg(const msg::Trajectory& m) {
  core::SharedPlan plan;
  plan.agent_id = m.agent_id();
  plan.stamp = from_msg_time(m.stamp());
  plan.start = from_msg_time(m.plan_start());
  plan.sequence = m.plan_number();
  plan.tube_radius = m.tube_radius();
  plan.knots.reserve(m.knots().size());
  for (const msg::TrajectoryKnot& mk : m.knots()) {
    core::PlanKnot k;
    k.t = mk.t();
    k.p_W = vec(mk.position());
    k.v_W = vec(mk.velocity_w());
    k.euler_zyx = vec(mk.euler_zyx());
    plan.knots.push_back(k);
  }
  return plan;
}

}  // namespace wingswarm::dds
