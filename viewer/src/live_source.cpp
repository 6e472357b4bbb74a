#include "wingswarm/viewer/live_source.hpp"

#include <wingswarm/msg/ClockPubSubTypes.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>
#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/StatusPubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <chrono>
#include <cmath>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::viewer {

namespace fdds = eprosima::fastdds::dds;

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

namespace {

AgentStatus from_msg(const msg::Status& m) {
  AgentStatus s;
  s.mode = m.mode();
  s.state_quality = m.state_quality();
  s.solve_time = m.solve_time();
  s.iterations = m.iterations();
  s.solver_result = m.solver_result();
  s.attempt = m.attempt();
  s.plan_age = m.plan_age();
  s.solves = m.solves();
  s.deadline_misses = m.deadline_misses();
  s.samples_rejected = m.samples_rejected();
  s.failsafe_cycles = m.failsafe_cycles();
  s.peers_seen = m.peers_seen();
  s.min_separation = m.min_separation();
  for (const msg::PeerLink& p : m.peers()) {
    s.peers.push_back({p.agent_id(), p.plan_age(), p.loss(), p.plan_loss()});
  }
  return s;
}

}  // namespace

// Declared after the model: the readers' callbacks use it, so they go first on destruction.
struct LiveSource::Readers {
  dds::Participant participant;
  std::unique_ptr<dds::Reader<msg::StatePubSubType>> state;
  std::unique_ptr<dds::Reader<msg::TrajectoryPubSubType>> trajectory;
  std::unique_ptr<dds::Reader<msg::StatusPubSubType>> status;
  std::unique_ptr<dds::Reader<msg::RcLinkHealthPubSubType>> rc_link;
  std::unique_ptr<dds::Reader<msg::ClockPubSubType>> clock;
  explicit Readers(const dds::ParticipantSettings& s) : participant(s) {}
};

LiveSource::LiveSource(const LiveSourceSettings& settings) : swarm_(settings.model) {
  dds::ParticipantSettings ps;
  ps.domain_id = settings.domain;
  ps.name = "wingswarm-view";
  ps.qos_file = settings.qos_file;
  ps.profile = settings.profile;
  ps.initial_peers = settings.peers;
  ps.security = settings.security;
  if (ps.security.enabled() && ps.security.identity.empty()) ps.security.identity = "recorder";
  readers_ = std::make_unique<Readers>(ps);
  dds::Participant& p = readers_->participant;
  // Each callback runs on the middleware's thread: convert, store under the lock, return.
  readers_->state = std::make_unique<dds::Reader<msg::StatePubSubType>>(
      p, dds::topics::kState, kViewReaderProfile,
      [this](const msg::State& m, const fdds::SampleInfo&) {
        const std::optional<core::MeasuredState> s = dds::from_msg(m);
        if (!s) return;
        std::lock_guard<std::mutex> lock(mutex_);
        swarm_.on_state(*s);
      });
  readers_->trajectory = std::make_unique<dds::Reader<msg::TrajectoryPubSubType>>(
      p, dds::topics::kTrajectory, kViewReaderProfile,
      [this](const msg::Trajectory& m, const fdds::SampleInfo&) {
        const core::SharedPlan plan = dds::from_msg(m);
        std::lock_guard<std::mutex> lock(mutex_);
        swarm_.on_plan(plan);
      });
  readers_->status = std::make_unique<dds::Reader<msg::StatusPubSubType>>(
      p, dds::topics::kStatus, kViewReaderProfile,
      [this](const msg::Status& m, const fdds::SampleInfo&) {
        const AgentStatus s = from_msg(m);
        const double stamp = dds::from_msg_time(m.stamp());
        const double now = steady_seconds();
        std::lock_guard<std::mutex> lock(mutex_);
        swarm_.on_status(m.agent_id(), s, stamp, now);
      });
  readers_->rc_link = std::make_unique<dds::Reader<msg::RcLinkHealthPubSubType>>(
      p, dds::topics::kRcLinkHealth, kViewReaderProfile,
      [this](const msg::RcLinkHealth& m, const fdds::SampleInfo&) {
        const RcLinkView v{m.link_state(),  m.round_trip_time(),     m.last_ack_age(),
                           m.frames_sent(), m.frames_acknowledged(), 0.0};
        const double now = steady_seconds();
        std::lock_guard<std::mutex> lock(mutex_);
        swarm_.on_rc_link(m.agent_id(), v, now);
      });
  readers_->clock = std::make_unique<dds::Reader<msg::ClockPubSubType>>(
      p, dds::topics::kClock, kViewReaderProfile,
      [this](const msg::Clock& m, const fdds::SampleInfo&) {
        const double t = dds::from_msg_time(m.clock());
        if (!std::isfinite(t)) return;
        std::lock_guard<std::mutex> lock(mutex_);
        swarm_.on_clock(t);
      });
}

LiveSource::~LiveSource() {
  // Readers first: no callback may run into a model being destroyed.
  readers_.reset();
}

Frame LiveSource::frame(double now) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return swarm_.frame(now);
}

std::uint64_t LiveSource::received() const {
  return readers_->state->received() + readers_->trajectory->received() +
         readers_->status->received() + readers_->rc_link->received() + readers_->clock->received();
}

}  // namespace wingswarm::viewer
