#include "surface_steps.hpp"

#include <wingswarm/msg/CommandPubSubTypes.h>

#include <chrono>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/trim.hpp"
#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::analysis {

void SurfaceStepSettings::validate() const {
  const auto check = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("steps: ") + what);
  };
  check(disarmed >= 0.1 && disarmed <= 10.0, "disarmed must be in [0.1, 10] s");
  check(settle >= 0.0 && settle <= 60.0, "settle must be in [0, 60] s");
  check(amplitude > 0.0 && amplitude <= 0.5, "amplitude must be in (0, 0.5] rad");
  check(hold > 0.0 && hold <= 5.0, "hold must be in (0, 5] s");
  check(rest > 0.0 && rest <= 30.0, "rest must be in (0, 30] s");
  check(rate >= 10.0 && rate <= 500.0, "rate must be in [10, 500] Hz");
}

double step_start(const SurfaceStepSettings& s, StepSurface surface) {
  return s.disarmed + s.settle + (static_cast<int>(surface) - 1) * (2.0 * s.hold + s.rest);
}

StepCommand step_command(const SurfaceStepSettings& s, const core::ActuatorCommand& trim,
                         double t) {
  StepCommand out;
  out.command = trim;
  out.command.mode = core::CommandMode::kTracking;
  out.command.armed = t >= s.disarmed;
  for (StepSurface f : {StepSurface::kAileron, StepSurface::kElevator, StepSurface::kRudder}) {
    const double t0 = step_start(s, f);
    if (t >= t0 && t < t0 + 2.0 * s.hold) {
      out.surface = f;
      double* v = f == StepSurface::kAileron    ? &out.command.aileron
                  : f == StepSurface::kElevator ? &out.command.elevator
                                                : &out.command.rudder;
      *v += t < t0 + s.hold ? s.amplitude : -s.amplitude;  // the doublet's second half undoes it
    }
  }
  return out;
}

core::ActuatorCommand cruise_trim(const agent::SwarmConfig& config) {
  const core::FlightModel model(core::load_aircraft(config.aircraft_file));
  const core::TrimResult trim =
      core::trim_level_flight(model, config.agent.controller.cruise_speed);
  if (!trim.converged) throw std::runtime_error("steps: no level trim at the cruise speed");
  core::ActuatorCommand c;
  c.aileron = trim.x(core::ix::kAileron);
  c.elevator = trim.x(core::ix::kElevator);
  c.rudder = trim.x(core::ix::kRudder);
  c.throttle = trim.u(core::iu::kThrottle);
  return c;
}

int run_surface_steps(const SurfaceStepOptions& o, std::FILE* log, const std::atomic<bool>& stop) {
  o.steps.validate();
  if (o.plane < 1) throw std::invalid_argument("steps: --id must be 1 or more");
  agent::SwarmConfig config = agent::load_swarm_config(o.config_file);
  config.validate();
  core::ActuatorCommand trim = cruise_trim(config);
  trim.agent_id = static_cast<core::AgentId>(o.plane);
  dds::ParticipantSettings ps;
  ps.domain_id = o.domain;
  ps.name = "wingswarm-steps";
  ps.profile = o.profile;
  ps.partition = dds::plane_partition(static_cast<std::uint32_t>(o.plane));
  dds::Participant participant(ps);
  dds::Writer<msg::CommandPubSubType> writer(participant, dds::topics::kCommand,
                                             dds::profiles::kCommand);
  std::ofstream csv;
  if (!o.out_csv.empty()) {
    csv.open(o.out_csv);
    if (!csv) throw std::runtime_error("steps: cannot write " + o.out_csv);
    csv.setf(std::ios::fixed);
    csv.precision(6);
    csv << "t,plane,surface,armed,aileron,elevator,rudder,throttle\n";
  }
  std::fprintf(log,
               "wingswarm steps: plane %d, trim aileron %.4f elevator %.4f rudder %.4f "
               "throttle %.3f; steps of %.3f rad for %.2f s from t = %.2f s\n",
               o.plane, trim.aileron, trim.elevator, trim.rudder, trim.throttle, o.steps.amplitude,
               o.steps.hold, step_start(o.steps, StepSurface::kAileron));
  std::fflush(log);
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / o.steps.rate));
  const auto t0 = Clock::now();
  auto next = t0;
  while (!stop.load()) {
    std::this_thread::sleep_until(next);
    next += period;
    const double since = std::chrono::duration<double>(Clock::now() - t0).count();
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() -
        o.epoch;
    StepCommand c = step_command(o.steps, trim, since);
    c.command.stamp = now;
    writer.write(dds::to_msg(c.command));
    if (csv) {
      csv << now << "," << o.plane << "," << static_cast<int>(c.surface) << ","
          << (c.command.armed ? 1 : 0) << "," << c.command.aileron << "," << c.command.elevator
          << "," << c.command.rudder << "," << c.command.throttle << "\n";
    }
  }
  return 0;
}

}  // namespace wingswarm::analysis
