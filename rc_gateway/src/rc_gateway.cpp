#include "wingswarm/rc/rc_gateway.hpp"

#include <cmath>
#include <stdexcept>

#include "rc_shared/rc_frame.hpp"

namespace wingswarm::rc {

namespace {
// The gateway only ever expects empty replies (acknowledgements and errors).
constexpr std::uint16_t kAckMaxPayload = 16;

bool armed_state(LinkState s) { return s == LinkState::kArmed || s == LinkState::kHold; }

FailsafePolicy checked_policy(const GatewaySettings& s) {
  const auto p = s.policy();
  if (!policy_valid(p)) {
    throw std::invalid_argument(
        "rc_gateway: failsafe timings must satisfy 0 < hold_after < failsafe_after");
  }
  return p;
}
}  // namespace

RcGateway::RcGateway(const GatewaySettings& settings)
    : settings_(settings),
      map_(settings.calibration),
      failsafe_(checked_policy(settings), map_.failsafe().data(), map_.count()),
      decoder_(kAckMaxPayload),
      monitor_(static_cast<std::uint64_t>(settings.ack_timeout_s * 1e6)) {
  last_sent_ = map_.failsafe();
}

CommandResult RcGateway::on_command(const core::ActuatorCommand& command, std::uint64_t now_us,
                                    double wall_time_s) {
  if (command.agent_id != settings_.agent_id) {
    ++counters_.commands_wrong_agent;
    return CommandResult::kWrongAgent;
  }
  const bool finite = std::isfinite(command.stamp) && std::isfinite(command.throttle) &&
                      std::isfinite(command.aileron) && std::isfinite(command.elevator) &&
                      std::isfinite(command.rudder);
  const auto pulses = finite && command.throttle >= 0.0 && command.throttle <= 1.0
                          ? map_.map(command)
                          : std::nullopt;
  if (!pulses) {
    ++counters_.commands_invalid;
    return CommandResult::kInvalid;
  }
  if (have_stamp_ && !(command.stamp > last_stamp_s_)) {
    ++counters_.commands_duplicate;
    return CommandResult::kDuplicate;
  }
  if (settings_.max_command_age_s > 0.0 &&
      std::abs(wall_time_s - command.stamp) > settings_.max_command_age_s) {
    ++counters_.commands_too_old;
    return CommandResult::kTooOld;
  }
  have_stamp_ = true;
  last_stamp_s_ = command.stamp;
  // Passive means the agent is not flying the plane: its outputs must not reach the servos.
  const bool armed = command.armed && command.mode != core::CommandMode::kPassive;
  Pulses p = *pulses;
  p[map_.arm_channel()] = armed ? kArmedPulse : kDisarmedPulse;
  failsafe_.on_fresh_input(clock32(now_us), armed, p.data());
  ++counters_.commands_accepted;
  return CommandResult::kAccepted;
}

OutgoingFrame RcGateway::tick(std::uint64_t now_us) {
  failsafe_.update(clock32(now_us));
  LinkState state = failsafe_.state();
  if (armed_state(state) && !armed_state(previous_state_)) link_reference_us_ = now_us;
  if (const auto ack = monitor_.last_ack_us(); ack && *ack > link_reference_us_)
    link_reference_us_ = *ack;
  const std::uint64_t silent_us = now_us > link_reference_us_ ? now_us - link_reference_us_ : 0;
  if (settings_.ack_loss_failsafe && armed_state(state) &&
      silent_us >= static_cast<std::uint64_t>(settings_.failsafe_after_s * 1e6)) {
    // The relay has been deaf for as long as its own failsafe takes: it is in failsafe now and
    // waits for a re-arm, so the gateway must not report (or believe) that it is armed.
    failsafe_.trip();
    ++counters_.ack_loss_trips;
    state = failsafe_.state();
  }
  previous_state_ = state;

  OutgoingFrame frame;
  frame.state = state;
  const std::uint16_t* out = failsafe_.output();
  for (std::size_t i = 0; i < map_.count(); ++i) frame.pulses[i] = out[i];
  frame.size =
      encode_set_raw_rc(frame.pulses.data(), map_.count(), frame.bytes.data(), frame.bytes.size());
  monitor_.on_sent(now_us);
  last_sent_ = frame.pulses;
  return frame;
}

void RcGateway::on_serial_bytes(const std::uint8_t* data, std::size_t size, std::uint64_t now_us) {
  MspFrame frame;
  for (std::size_t i = 0; i < size; ++i) {
    decoder_.push(data[i]);
    while (decoder_.poll(&frame)) {
      if (frame.command != kMspSetRawRc || frame.direction == MspDirection::kRequest) {
        ++counters_.unexpected_frames;
      } else if (frame.direction == MspDirection::kError) {
        ++counters_.error_replies;
      } else if (frame.size != 0) {
        ++counters_.unexpected_frames;
      } else {
        monitor_.on_ack(now_us);
      }
    }
  }
}

LinkHealth RcGateway::health(std::uint64_t now_us) const {
  LinkHealth h;
  h.agent_id = settings_.agent_id;
  h.frames_sent = monitor_.frames_sent();
  h.frames_acknowledged = monitor_.frames_acknowledged();
  if (const auto rtt = monitor_.round_trip_us())
    h.round_trip_time_s = 1e-6 * static_cast<double>(*rtt);
  if (const auto ack = monitor_.last_ack_us()) {
    h.last_ack_age_s = now_us > *ack ? 1e-6 * static_cast<double>(now_us - *ack) : 0.0;
  }
  h.state = failsafe_.state();
  h.channels = last_sent_;
  h.channel_count = map_.count();
  return h;
}

}  // namespace wingswarm::rc
