#include "gateway.hpp"

#include <wingswarm/msg/StatePubSubTypes.h>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <sstream>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::mocap {

dds::ParticipantSettings participant_settings(const DdsSettings& s) {
  dds::ParticipantSettings ps;
  ps.domain_id = s.domain_id;
  ps.name = s.participant_name;
  ps.qos_file = s.qos_file;
  ps.transport = s.udp_only ? dds::Transport::kUdpOnly : dds::Transport::kDefault;
  ps.partition = dds::kMocapPartition;
  ps.security = {s.secure_dir, s.identity.empty() ? "mocap_gateway" : s.identity};
  return ps;
}

struct Gateway::Dds {
  explicit Dds(const DdsSettings& s)
      : participant(participant_settings(s)),
        writer(participant, dds::topics::kState, dds::profiles::kState) {}
  dds::Participant participant;
  dds::Writer<msg::StatePubSubType> writer;
};

double system_clock_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Gateway::Gateway(const GatewayConfig& config, std::function<double()> clock)
    : config_(config),
      clock_(std::move(clock)),
      planes_(config.planes, config.axes.conversion(), config.estimator) {
  if (config.source == SourceKind::kNatNet) {
    natnet_ = std::make_unique<NatNetClient>(config.natnet, clock_);
  } else {
    vrpn_ = std::make_unique<VrpnClient>(config.vrpn, clock_);
  }
  dds_ = std::make_unique<Dds>(config.dds);
}

Gateway::~Gateway() = default;

void Gateway::run(const std::atomic<bool>& stop) {
  while (!stop.load()) step(kPollInterval);
}

bool Gateway::stream_alive(double now) const {
  if (natnet_) return now - natnet_->last_frame_receipt() <= config_.silence_timeout();
  // A closed connection is a stopped stream, however recent its last pose.
  return vrpn_->connected() && now - vrpn_->last_pose_receipt() <= config_.silence_timeout();
}

void Gateway::step(double max_wait) {
  if (natnet_) {
    natnet_->poll(max_wait, *this);
  } else {
    vrpn_->poll(max_wait, *this);
  }
  const double now = clock_();
  // Half a frame of the server's time: the bodies of one frame share it, the next is a period on.
  const double margin = 0.5 / config_.frame_rate;
  const bool alive = stream_alive(now);
  for (const auto& s : planes_.check_silence(now, config_.silence_timeout(), alive, margin)) {
    publish(s);
  }
}

void Gateway::on_rigid_body(const RigidBodyObservation& body) {
  if (const auto s = planes_.observe(body)) publish(*s);
}

void Gateway::on_rigid_body_names(const std::map<std::int32_t, std::string>& names) {
  planes_.set_rigid_body_names(names);
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    if (!planes_.bound(i)) {
      spdlog::warn("natnet: no rigid body named in the config for agent {}",
                   planes_.estimator(i).agent_id());
    }
  }
}

void Gateway::on_source_restart() {
  ++counters_.restarts;
  planes_.restart();
}

void Gateway::publish(const core::MeasuredState& s) {
  if (dds_->writer.write(dds::to_msg(s))) {
    ++counters_.published;
    if (s.quality != core::StateQuality::kValid && s.quality != core::StateQuality::kFirstFrame) {
      ++counters_.invalid_published;
    }
  } else {
    ++counters_.write_failures;
  }
}

std::string Gateway::summary() const {
  std::ostringstream o;
  o << "published " << counters_.published << " (invalid " << counters_.invalid_published
    << ", write failures " << counters_.write_failures << "), restarts " << counters_.restarts
    << " (clock resets " << planes_.clock_resets() << "), unbound bodies "
    << planes_.unbound_observations();
  if (natnet_) {
    const auto& c = natnet_->counters();
    o << "; natnet packets " << c.packets << ", frames " << c.frames << ", dropped " << c.dropped
      << " (oversized " << c.oversized;
    for (std::size_t e = 1; e < c.dropped_by_error.size(); ++e) {
      if (c.dropped_by_error[e] != 0) {
        o << ", " << natnet::to_string(static_cast<natnet::ParseError>(e)) << " "
          << c.dropped_by_error[e];
      }
    }
    o << "), foreign " << c.foreign << ", unsolicited server infos " << c.unsolicited;
    const auto& t = natnet_->timeline();
    o << "; frames on the time base " << t.accepted << " (new bases " << t.new_bases
      << "), dropped as old " << t.old << ", implausible number or time " << t.implausible
      << ", while acquiring " << t.acquiring << "; implausible transmit ticks "
      << c.latency_outliers;
    const auto& echo = natnet_->echo();
    char clock[160];
    if (echo.ready()) {
      std::snprintf(clock, sizeof clock,
                    "; clock: offset %.6f s (echo's %.6f s), server clock drift %+.1f ppm, echo "
                    "round trip %.2f ms (answers %llu, unknown %llu)",
                    natnet_->clock_offset(), echo.offset(system_clock_seconds()),
                    -echo.drift() * 1e6, echo.best_round_trip() * 1e3,
                    static_cast<unsigned long long>(echo.counters().used),
                    static_cast<unsigned long long>(c.echo_unknown));
    } else {
      std::snprintf(clock, sizeof clock,
                    "; clock: offset %.6f s, no echo answers (drift not measured)",
                    natnet_->clock_offset());
    }
    o << clock;
  } else {
    const auto c = vrpn_->counters();
    o << "; vrpn connections " << c.connections << ", failed connects " << c.connect_failures
      << ", bad cookies " << c.bad_cookies << ", bad framing " << c.bad_lengths
      << ", remote closes " << c.remote_closes << ", idle timeouts " << c.idle_timeouts
      << ", poses " << c.stream.poses << ", bad pose lengths " << c.stream.bad_pose_lengths
      << ", bad descriptions " << c.stream.bad_descriptions;
  }
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    const auto& e = planes_.estimator(i).counters();
    o << "; agent " << planes_.estimator(i).agent_id() << ": jumps " << e.rejected_jumps
      << ", untracked " << e.untracked << ", silences " << e.silences;
  }
  return o.str();
}

}  // namespace wingswarm::mocap
