#include "agent_node.hpp"

#include <wingswarm/msg/ClockPubSubTypes.h>
#include <wingswarm/msg/CommandPubSubTypes.h>
#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/StatusPubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include "wingswarm/agent/agent_log.hpp"
#include "wingswarm/agent/message_channel.hpp"
#include "wingswarm/agent/peer_links.hpp"
#include "wingswarm/agent/planning_agent.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::agent {
namespace {

namespace fdds = eprosima::fastdds::dds;
using SteadyClock = std::chrono::steady_clock;

// Peers' plans stamped or starting further than this from now are refused [s] (clocks are
// synchronized to milliseconds; a plan spans about a second).
constexpr double kMaxPlanSkew = 5.0;
// peer_links.csv gets a row per peer this often [s].
constexpr double kPeerLinkLogPeriod = 0.1;

double steady_seconds() {
  return std::chrono::duration<double>(SteadyClock::now().time_since_epoch()).count();
}
double system_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// What the middleware's threads hand to the agent's loop.
struct Inbox {
  std::mutex mutex;
  std::condition_variable changed;
  std::optional<core::MeasuredState> state;     // newest own state
  // Peers' plans in arrival order, each with the swarm time it may be used from (the receive
  // path's added delay; -inf without one) and its sender's count of samples sent.
  struct Arrival {
    double release;
    core::SharedPlan plan;
    std::uint32_t count;
  };
  std::deque<Arrival> plans;
  std::map<core::AgentId, std::uint64_t> plans_from;  // plans received per peer (lockstep)
  std::map<core::AgentId, fdds::InstanceHandle_t> writer_of;  // each peer id's writer
  std::map<core::AgentId, double> writer_seen;  // steady time of its last sample [s]
  std::deque<msg::Clock> ticks;
  std::uint64_t states_rejected = 0;            // malformed own states
  std::uint64_t plans_impostor = 0;             // plans under our id, or a second writer's
  std::uint64_t plans_wrong_partition = 0;      // a plane's partition carrying another id's plan
  std::uint64_t plans_unknown = 0;              // plans under an id that is no plane of the swarm
  std::uint64_t plans_late = 0;                 // lockstep: stamps beyond the current tick
};

// The status topic's sample from the agent's counters.
msg::Status make_status(const PlanningAgent& agent, double now, const PlanOutcome* last,
                        const PeerLinks& peers, std::uint64_t published, std::uint64_t rejected,
                        std::uint64_t failsafe_cycles, core::StateQuality quality, bool ready) {
  const AgentStats s = agent.stats();
  msg::Status m;
  m.agent_id(agent.id());
  m.stamp(dds::to_msg_time(now));
  m.mode(static_cast<std::uint8_t>(agent.mode()));
  m.state_quality(static_cast<std::uint8_t>(quality));
  if (last != nullptr) {
    m.solve_time(last->wall_time);
    m.iterations(static_cast<std::uint32_t>(last->iterations));
    m.solver_result(static_cast<std::uint8_t>(last->result.status));
    m.attempt(static_cast<std::uint8_t>(last->taken));
  } else {
    m.solver_result(msg::SolverResult::kNotRun);
  }
  const core::TvlqrPolicy& policy = agent.controller().policy();
  m.plan_age(policy.empty() ? -1.0 : now - policy.start_time());
  m.solves(s.solves);
  m.deadline_misses(s.controller.late);
  m.plans_published(published);
  m.samples_rejected(rejected + s.plans_rejected);
  m.failsafe_cycles(failsafe_cycles);
  const core::TrajectoryObstacleMap& map = agent.controller().obstacles();
  m.peers_seen(static_cast<std::uint32_t>(map.peers().size()));
  double closest = std::numeric_limits<double>::infinity();
  if (!policy.empty()) {
    const core::HermiteTrajectory& plan = policy.plan();
    for (int k = 0; k <= plan.intervals(); ++k) {
      const double tk = plan.knot_time(k);
      closest = std::min(closest, map.clearance(plan.state(tk).segment<3>(core::ix::kPx), tk));
    }
  }
  m.min_separation(std::isfinite(closest) ? closest : -1.0);
  m.ready(ready);
  std::vector<msg::PeerLink> links;
  for (const PeerLink& l : peers.links()) {
    if (links.size() >= 32) break;
    msg::PeerLink p;
    p.agent_id(l.id);
    p.plan_age(l.age(now));
    p.loss(l.loss());
    p.received(l.received);
    p.plan_loss(l.plan_loss());
    p.margin(map.margin(l.id));
    links.push_back(p);
  }
  m.peers(links);
  return m;
}

// A measured state carried forward to time t with its velocity and body rates held (the pose
// only; rates and quality as measured). Yaw stays continuous.
core::MeasuredState predicted(const core::MeasuredState& m, double t) {
  const double dt = t - m.stamp;
  if (!(dt > 0.0)) return m;
  core::MeasuredState p = m;
  p.stamp = t;
  p.p_W = m.p_W + dt * m.v_W;
  const Eigen::Vector3d turn = dt * m.w_B;
  Eigen::Matrix3d r = core::rotation_matrix(m.euler_zyx);
  if (turn.norm() > 0.0) {
    r = r * Eigen::AngleAxisd(turn.norm(), turn.normalized()).toRotationMatrix();
  }
  p.euler_zyx = core::euler_from_rotation(r);
  const double turns = std::remainder(p.euler_zyx(2) - m.euler_zyx(2), 2.0 * std::numbers::pi);
  p.euler_zyx(2) = m.euler_zyx(2) + turns;
  return p;
}

class AgentNode {
 public:
  AgentNode(const AgentOptions& o, const std::atomic<bool>& stop);
  int run();

 private:
  void on_state(const msg::State& m);
  void on_plan(const msg::Trajectory& m, const fdds::SampleInfo& info, core::AgentId partition);
  void on_clock(const msg::Clock& m);
  // Hands plans received to the agent (lockstep: only those stamped before `before`); swarm time
  // now [s].
  void drain_plans(double before, double now);
  void publish(const Publication& pub);
  void publish_copy();  // the next copy of the newest plan, if one is due
  void publish_status(double now, bool ready);
  void log_peer_links(double now);
  bool discovered() const;
  int run_real_time();
  int run_lockstep();
  void print_summary() const;

  const AgentOptions& options_;
  const std::atomic<bool>& stop_;
  SwarmConfig config_;
  core::FlightModel model_;
  std::unique_ptr<PlanningAgent> agent_;
  RunFolder run_;
  AgentLog log_;
  PeerLinks peers_;
  Inbox inbox_;
  MessageChannel receive_;  // the receive path's added delay (real time)
  std::uint64_t plans_held_back_ = 0;
  std::uint64_t plan_copies_dropped_ = 0;  // copies of plans already held
  std::uint64_t plans_old_ = 0;            // older than a plan held: late, or replayed
  std::uint32_t samples_sent_ = 0;         // trajectory samples written, copies included
  int copies_left_ = 0;
  std::optional<msg::Trajectory> copy_;
  double peer_links_logged_ = -1e300;  // swarm time of the last peer_links rows
  std::optional<PlanOutcome> last_outcome_;
  std::uint64_t published_ = 0, failsafe_cycles_ = 0, overruns_ = 0;
  std::uint64_t plans_off_time_ = 0;  // peers' plans stamped far from now
  core::StateQuality quality_ = core::StateQuality::kStale;
  // DDS entities, declared last so that they go first (their callbacks use the members above).
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<msg::TrajectoryPubSubType>> trajectory_writer_;
  std::unique_ptr<dds::Writer<msg::CommandPubSubType>> command_writer_;
  std::unique_ptr<dds::Writer<msg::StatusPubSubType>> status_writer_;
  std::unique_ptr<dds::Reader<msg::StatePubSubType>> state_reader_;
  // One reader per plane, of that plane's partition: access control lets only that plane's agent
  // write there. Our own partition's reader finds a second agent started under our id.
  std::vector<std::unique_ptr<dds::Reader<msg::TrajectoryPubSubType>>> trajectory_readers_;
  std::unique_ptr<dds::Reader<msg::ClockPubSubType>> clock_reader_;
};

SwarmConfig load_config(const AgentOptions& o) {
  SwarmConfig c = load_swarm_config(o.config_file);
  for (const std::string& s : o.sets) set_field(&c, s);
  c.validate();
  if (o.id < 1 || o.id > static_cast<core::AgentId>(c.scenario.planes)) {
    throw std::invalid_argument("--id " + std::to_string(o.id) + " is not a plane of " +
                                o.config_file + " (planes 1.." +
                                std::to_string(c.scenario.planes) + ")");
  }
  return c;
}

AgentNode::AgentNode(const AgentOptions& o, const std::atomic<bool>& stop)
    : options_(o),
      stop_(stop),
      config_(load_config(o)),
      model_(core::load_aircraft(config_.aircraft_file)),
      run_(o.out_dir.empty() ? RunFolder() : RunFolder(o.out_dir)),
      log_(run_.enabled() ? &run_ : nullptr),
      receive_(config_.network.receive, random_stream(config_.seed, o.id, Purpose::kMessages)) {
  if (options_.clock == ClockMode::kReal) {
    // Real time: a CPU-time stop is Ipopt's safety net; the interval's deadline is the budget.
    config_.agent.planner.cpu_time_budget = config_.agent.controller.replan_interval;
  }
  PlaneSetup s = plane_setup(config_, model_, static_cast<int>(o.id) - 1);
  agent_ = std::make_unique<PlanningAgent>(model_, s.id, std::move(s.settings), std::move(s.pattern),
                                           steady_seconds);
  run_.write_file("config.yaml", to_yaml(config_));

  const bool lockstep = options_.clock == ClockMode::kLockstep;
  dds::ParticipantSettings ps;
  ps.domain_id = o.domain;
  ps.name = "wingswarm-agent-" + std::to_string(o.id);
  ps.qos_file = o.qos_file;
  ps.profile = o.profile;
  ps.initial_peers = o.peers;
  ps.partition = dds::plane_partition(o.id);
  ps.security = o.security;
  if (ps.security.enabled() && ps.security.identity.empty()) {
    ps.security.identity = "agent" + std::to_string(o.id);
  }
  participant_ = std::make_unique<dds::Participant>(ps);
  const char* traj = lockstep ? dds::profiles::kLockstepTrajectory : dds::profiles::kTrajectory;
  trajectory_writer_ = std::make_unique<dds::Writer<msg::TrajectoryPubSubType>>(
      *participant_, dds::topics::kTrajectory, traj);
  command_writer_ = std::make_unique<dds::Writer<msg::CommandPubSubType>>(
      *participant_, dds::topics::kCommand,
      lockstep ? dds::profiles::kLockstepCommand : dds::profiles::kCommand);
  status_writer_ = std::make_unique<dds::Writer<msg::StatusPubSubType>>(
      *participant_, dds::topics::kStatus,
      lockstep ? dds::profiles::kLockstepStatus : dds::profiles::kStatus);
  state_reader_ = std::make_unique<dds::Reader<msg::StatePubSubType>>(
      *participant_, dds::topics::kState,
      lockstep ? dds::profiles::kLockstepState : dds::profiles::kState,
      [this](const msg::State& m, const fdds::SampleInfo&) { on_state(m); });
  for (core::AgentId peer = 1; peer <= static_cast<core::AgentId>(config_.scenario.planes);
       ++peer) {
    trajectory_readers_.push_back(std::make_unique<dds::Reader<msg::TrajectoryPubSubType>>(
        *participant_, dds::topics::kTrajectory, traj,
        [this, peer](const msg::Trajectory& m, const fdds::SampleInfo& info) {
          on_plan(m, info, peer);
        },
        dds::plane_partition(peer)));
  }
  if (lockstep) {
    clock_reader_ = std::make_unique<dds::Reader<msg::ClockPubSubType>>(
        *participant_, dds::topics::kClock, dds::profiles::kClock,
        [this](const msg::Clock& m, const fdds::SampleInfo&) { on_clock(m); });
  }
}

void AgentNode::on_state(const msg::State& m) {
  if (m.agent_id() != agent_->id()) return;  // another plane's
  std::string why;
  std::optional<core::MeasuredState> s = dds::from_msg(m, &why);
  std::lock_guard<std::mutex> lock(inbox_.mutex);
  if (!s) {
    ++inbox_.states_rejected;
    return;
  }
  if (inbox_.state && s->stamp < inbox_.state->stamp) return;  // an older frame, reordered
  inbox_.state = *s;
  inbox_.changed.notify_all();
}

void AgentNode::on_plan(const msg::Trajectory& m, const fdds::SampleInfo& info,
                        core::AgentId partition) {
  const core::AgentId peer = m.agent_id();
  std::lock_guard<std::mutex> lock(inbox_.mutex);
  if (partition == agent_->id()) {
    // Our own writer's samples come back; anyone else's in our partition is an impostor.
    if (info.publication_handle != trajectory_writer_->handle()) ++inbox_.plans_impostor;
    return;
  }
  if (peer < 1 || peer > static_cast<core::AgentId>(config_.scenario.planes)) {
    ++inbox_.plans_unknown;  // not a plane of this swarm
    return;
  }
  if (peer != partition) {
    // Plane `partition`'s writer (the only one access control admits there) speaking for another.
    ++inbox_.plans_wrong_partition;
    return;
  }
  const double now = steady_seconds();
  auto [it, first] = inbox_.writer_of.try_emplace(peer, info.publication_handle);
  if (!first && it->second != info.publication_handle) {
    // A second participant claiming this peer's id: ignored while the first is alive (a restarted
    // agent's new writer takes over once the old one has been silent for a second).
    if (now - inbox_.writer_seen[peer] < 1.0) {
      ++inbox_.plans_impostor;
      return;
    }
    it->second = info.publication_handle;
  }
  inbox_.writer_seen[peer] = now;
  double release = -std::numeric_limits<double>::infinity();
  if (options_.clock == ClockMode::kReal && receive_.active()) {
    const MessageChannel::Draw d = receive_.draw();
    release = system_seconds() - options_.epoch + d.delay;
    if (d.held_back) ++plans_held_back_;
  }
  inbox_.plans.push_back({release, dds::from_msg(m), m.send_count()});
  ++inbox_.plans_from[peer];
  inbox_.changed.notify_all();
}


void AgentNode::on_clock(const msg::Clock& m) {
  std::lock_guard<std::mutex> lock(inbox_.mutex);
  inbox_.ticks.push_back(m);
  inbox_.changed.notify_all();
}

void AgentNode::drain_plans(double before, double now) {
  std::deque<Inbox::Arrival> due;
  {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    // Lockstep: a plan published at this tick or later waits (the one-process simulator delivers
    // it after this cycle too). Real time: a plan waits for its receive-path delay.
    std::deque<Inbox::Arrival> later;
    for (Inbox::Arrival& a : inbox_.plans) {
      const bool ready = std::isfinite(before) ? a.plan.stamp < before - 1e-6 : a.release <= now;
      (ready ? due : later).push_back(std::move(a));
    }
    inbox_.plans.swap(later);
  }
  for (const Inbox::Arrival& a : due) {
    const core::SharedPlan& p = a.plan;
    // A plan is judged on its own stamps: one published or starting far from now is dropped.
    if (!(std::abs(p.stamp - now) <= kMaxPlanSkew && std::abs(p.start - now) <= kMaxPlanSkew)) {
      ++plans_off_time_;
      continue;
    }
    // A copy of the plan held is counted by the link and goes no further; so does an older plan
    // (late, or replayed by someone who captured it).
    const PeerLinks::Arrival arrival = peers_.on_plan(p.agent_id, p.sequence, p.stamp, a.count);
    if (arrival == PeerLinks::Arrival::kCopy) ++plan_copies_dropped_;
    if (arrival == PeerLinks::Arrival::kOld) ++plans_old_;
    if (arrival != PeerLinks::Arrival::kNew) continue;
    agent_->receive(p);
  }
}

void AgentNode::publish(const Publication& pub) {
  if (!pub.plan) return;
  try {
    msg::Trajectory m = dds::to_msg(*pub.plan);
    m.send_count(++samples_sent_);
    trajectory_writer_->write(m);
    ++published_;
    // Real time: the copies follow one control cycle apart (lockstep counts plans exactly).
    copies_left_ = options_.clock == ClockMode::kReal ? config_.plan_copies - 1 : 0;
    if (copies_left_ > 0) copy_ = std::move(m);
  } catch (const std::exception& e) {  // more knots than a datagram carries: a bug, not a crash
    std::fprintf(stderr, "wingswarm-agent %u: plan not published: %s\n", agent_->id(), e.what());
  }
}

void AgentNode::publish_copy() {
  if (copies_left_ <= 0 || !copy_) return;
  copy_->send_count(++samples_sent_);
  trajectory_writer_->write(*copy_);
  if (--copies_left_ == 0) copy_.reset();
}

void AgentNode::publish_status(double now, bool ready) {
  std::uint64_t rejected = 0;
  {
    std::lock_guard<std::mutex> lock(inbox_.mutex);
    rejected = inbox_.states_rejected + inbox_.plans_impostor + inbox_.plans_unknown +
               inbox_.plans_wrong_partition + plans_off_time_;
  }
  status_writer_->write(make_status(*agent_, now, last_outcome_ ? &*last_outcome_ : nullptr, peers_,
                                    published_, rejected, failsafe_cycles_, quality_, ready));
  log_peer_links(now);
}

void AgentNode::log_peer_links(double now) {
  if (!run_.enabled() || now - peer_links_logged_ < kPeerLinkLogPeriod - 1e-9) return;
  peer_links_logged_ = now;
  if (!run_.has("peer_links")) {
    run_.open_csv("peer_links", {"t", "plane", "peer", "plan_age", "loss", "received", "missed",
                                 "out_of_order", "margin", "plans", "plans_missed"});
  }
  const core::TrajectoryObstacleMap& map = agent_->controller().obstacles();
  for (const PeerLink& l : peers_.links()) {
    run_.row("peer_links", {now, static_cast<double>(agent_->id()), static_cast<double>(l.id),
                            l.age(now), l.loss(), static_cast<double>(l.received),
                            static_cast<double>(l.missed), static_cast<double>(l.out_of_order),
                            map.margin(l.id), static_cast<double>(l.plans),
                            static_cast<double>(l.plans_missed)});
  }
}

bool AgentNode::discovered() const {
  const int peers = config_.scenario.planes - 1;
  // Every peer's trajectory writer matched with our reader of its partition, and that peer's
  // reader with our writer (participants, not endpoints: the world reads plans too), and the
  // world's state, clock and command ends.
  const auto readers = trajectory_writer_->matched_participants();
  int both = 0;
  for (std::size_t i = 0; i < trajectory_readers_.size(); ++i) {
    if (static_cast<core::AgentId>(i + 1) == agent_->id()) continue;
    for (const auto& p : trajectory_readers_[i]->matched_participants()) {
      if (readers.count(p) != 0) {
        ++both;
        break;
      }
    }
  }
  return both >= peers && state_reader_->matched_writers() >= 1 &&
         command_writer_->matched_readers() >= 1 &&
         (clock_reader_ == nullptr || clock_reader_->matched_writers() >= 1);
}

int AgentNode::run_lockstep() {
  const double control_period = config_.agent.controller.control_period;
  double last_status = -1.0;
  bool flying = false;
  while (!stop_.load()) {
    std::optional<msg::Clock> tick;
    {
      std::unique_lock<std::mutex> lock(inbox_.mutex);
      inbox_.changed.wait_for(lock, std::chrono::milliseconds(50),
                              [&] { return !inbox_.ticks.empty() || stop_.load(); });
      if (!inbox_.ticks.empty()) {
        tick = inbox_.ticks.front();
        inbox_.ticks.pop_front();
      }
    }
    if (!tick) {
      // Until the world starts: say whether discovery is done, ten times a second.
      const double now = steady_seconds();
      if (!flying && now - last_status > 0.1) {
        publish_status(0.0, discovered());
        last_status = now;
      }
      continue;
    }
    if (tick->finished()) break;
    flying = true;
    const double t = static_cast<double>(tick->step()) * tick->step_size();
    // Wait for this tick's own state and for every plan the peers published before it.
    const auto published = tick->plans_published();
    core::MeasuredState measured;
    {
      std::unique_lock<std::mutex> lock(inbox_.mutex);
      const auto ready = [&] {
        if (stop_.load()) return true;
        if (!inbox_.state || std::abs(inbox_.state->stamp - t) > 1e-6) return false;
        for (std::size_t j = 0; j < published.size(); ++j) {
          const auto peer = static_cast<core::AgentId>(j + 1);
          if (peer == agent_->id()) continue;
          const auto it = inbox_.plans_from.find(peer);
          if ((it == inbox_.plans_from.end() ? 0u : it->second) < published[j]) return false;
        }
        return true;
      };
      // In slices, so that a signal (which notifies nothing) ends the wait within 50 ms.
      const double give_up = steady_seconds() + options_.lockstep_timeout;
      while (!ready() && steady_seconds() < give_up) {
        inbox_.changed.wait_for(lock, std::chrono::milliseconds(50));
      }
      if (!ready()) {
        std::string missing;
        if (!inbox_.state || std::abs(inbox_.state->stamp - t) > 1e-6) {
          missing += " own state (newest " +
                     (inbox_.state ? std::to_string(inbox_.state->stamp) : std::string("none")) + ")";
        }
        for (std::size_t j = 0; j < published.size(); ++j) {
          const auto peer = static_cast<core::AgentId>(j + 1);
          const std::uint64_t got = inbox_.plans_from.count(peer) ? inbox_.plans_from[peer] : 0;
          if (peer != agent_->id() && got < published[j]) {
            missing += " plans of " + std::to_string(peer) + " (" + std::to_string(got) + " of " +
                       std::to_string(published[j]) + ")";
          }
        }
        std::fprintf(stderr, "wingswarm-agent %u: lockstep tick t = %.3f: missing%s after %.0f s; "
                     "flying on without them\n", agent_->id(), t, missing.c_str(),
                     options_.lockstep_timeout);
      }
      if (stop_.load()) break;
      measured = inbox_.state ? *inbox_.state : core::MeasuredState{};
    }
    drain_plans(t, t);
    quality_ = measured.quality;
    const core::ControlOutput out = agent_->update(t, measured);
    if (out.planning_due) {
      if (std::optional<PlanRequest> request = agent_->take_request()) {
        request->cancel = &stop_;
        PlanOutcome o = agent_->solve(*request);
        const bool overrun = o.wall_time > config_.agent.controller.replan_interval;
        if (overrun) ++overruns_;
        last_outcome_ = o;
        const Publication pub = agent_->finish(std::move(o), t);
        publish(pub);
        log_.plan(t, agent_->id(), *last_outcome_, overrun, pub);
      }
    }
    publish_status(t, true);
    command_writer_->write(dds::to_msg(out.command));
    log_.cycle(t, agent_->id(), measured.stamp, out, std::numeric_limits<double>::quiet_NaN());
    if (std::fmod(t + 1e-9, config_.agent.controller.replan_interval) < control_period) run_.flush();
  }
  return 0;
}

int AgentNode::run_real_time() {
  const double period = config_.agent.controller.control_period;
  const double big_t = config_.agent.controller.replan_interval;
  // The planning thread: one interval's request at a time, each stopped at its deadline.
  std::mutex mutex;
  std::condition_variable wake;
  std::optional<PlanRequest> pending;
  std::optional<PlanOutcome> done;
  bool quit = false;
  std::thread planner([&] {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      wake.wait(lock, [&] { return pending.has_value() || quit; });
      if (quit) return;
      PlanRequest request = std::move(*pending);
      pending.reset();
      lock.unlock();
      PlanOutcome o = agent_->solve(request);
      lock.lock();
      done = std::move(o);
    }
  });

  const auto step = std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(period));
  auto next = SteadyClock::now();
  double last_status = -1e9;
  bool had_state = false;
  double last_glide_shared = -1e9;  // [s]
  while (!stop_.load()) {
    std::this_thread::sleep_until(next);
    next += step;
    if (SteadyClock::now() > next) next = SteadyClock::now() + step;  // fell behind: no burst
    const double t = system_seconds() - options_.epoch;
    // The controller's time: when this cycle's command acts (command_latency on).
    const double t_act = t + options_.command_latency;
    publish_copy();
    drain_plans(std::numeric_limits<double>::infinity(), t);
    std::optional<PlanOutcome> outcome;
    {
      std::lock_guard<std::mutex> lock(mutex);
      outcome.swap(done);
    }
    if (outcome) {
      const bool overrun = outcome->wall_time > big_t;
      if (overrun) ++overruns_;
      last_outcome_ = *outcome;
      const Publication pub = agent_->finish(std::move(*outcome), t_act);
      publish(pub);
      // Logged at the interval's start, when the problem was posed (t0 - T).
      log_.plan(last_outcome_->t0 - big_t, agent_->id(), *last_outcome_, overrun, pub);
    }
    std::optional<core::MeasuredState> measured;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      measured = inbox_.state;
    }
    // Before the throw only a valid state is used: the controller takes a state without
    // velocities (a first frame, after a gap) for its trim at the origin, which may activate it.
    const bool thrown = agent_->stats().controller.activation_time >= 0.0;
    const bool usable = measured && t - measured->stamp <= options_.state_timeout &&
                        measured->quality != core::StateQuality::kTrackingLost &&
                        measured->quality != core::StateQuality::kStale &&
                        (thrown || measured->valid());
    core::ControlOutput out;
    if (!measured && !had_state) {
      // Not yet tracked (the world or the mocap gateway is not up): nothing to command.
      if (t - last_status >= options_.status_period - 1e-6) {
        publish_status(t, discovered());
        last_status = t;
      }
      continue;
    }
    had_state = true;
    if (!usable) {
      // Fixed-wing failsafe: no state, no feedback; glide wings level until state is back. A
      // plane not yet thrown stays passive and disarmed: its RC link arms on its first active
      // command. Once the plan is dropped, peers get the glide's prediction at once and every
      // interval after.
      out = agent_->failsafe(t_act);
      if (out.share_flight ||
          (agent_->controller().lost() && t - last_glide_shared >= big_t - 1e-6)) {
        publish(agent_->shared_flight(t_act));
        last_glide_shared = t;
      }
      quality_ = measured ? measured->quality : core::StateQuality::kStale;
      ++failsafe_cycles_;
    } else {
      quality_ = measured->quality;
      out = agent_->update(t_act, options_.command_latency > 0.0 && measured->valid()
                                      ? predicted(*measured, t_act)
                                      : *measured);
      // Back from the failsafe: the dropped plan or the fallback flies until the plan posed now.
      if (out.share_flight) publish(agent_->shared_flight(t_act));
      if (out.planning_due) {
        if (std::optional<PlanRequest> request = agent_->take_request()) {
          // Ready before the cycle that switches to it, at t0.
          request->deadline = steady_seconds() + (request->problem().t0 - t_act) - 0.003;
          request->cancel = &stop_;
          std::lock_guard<std::mutex> lock(mutex);
          pending = std::move(request);
          wake.notify_one();
        }
      }
    }
    command_writer_->write(dds::to_msg(out.command));
    log_.cycle(t_act, agent_->id(), measured ? measured->stamp : 0.0, out,
               std::numeric_limits<double>::quiet_NaN());
    if (t - last_status >= options_.status_period - 1e-6) {
      publish_status(t, discovered());
      last_status = t;
      run_.flush();
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    quit = true;
    wake.notify_one();
  }
  planner.join();
  return 0;
}

void AgentNode::print_summary() const {
  const AgentStats s = agent_->stats();
  std::printf("wingswarm-agent %u: %llu solves (%llu plans accepted, %llu failed, %llu late), "
              "%llu overruns, %llu deadline stops, %llu plans published, %llu received "
              "(%llu rejected), %llu failsafe cycles\n",
              agent_->id(), static_cast<unsigned long long>(s.solves),
              static_cast<unsigned long long>(s.controller.accepted),
              static_cast<unsigned long long>(s.controller.failed),
              static_cast<unsigned long long>(s.controller.late),
              static_cast<unsigned long long>(overruns_),
              static_cast<unsigned long long>(s.deadline_stops),
              static_cast<unsigned long long>(published_),
              static_cast<unsigned long long>(s.plans_received),
              static_cast<unsigned long long>(s.plans_rejected),
              static_cast<unsigned long long>(failsafe_cycles_));
  std::fflush(stdout);
}

int AgentNode::run() {
  const int rc = options_.clock == ClockMode::kLockstep ? run_lockstep() : run_real_time();
  run_.flush();
  if (run_.enabled()) {
    const AgentStats s = agent_->stats();
    std::uint64_t impostors = 0, states_rejected = 0, unknown = 0, wrong_partition = 0;
    {
      std::lock_guard<std::mutex> lock(inbox_.mutex);
      impostors = inbox_.plans_impostor;
      wrong_partition = inbox_.plans_wrong_partition;
      unknown = inbox_.plans_unknown;
      states_rejected = inbox_.states_rejected;
    }
    std::ostringstream o;
    o << "id: " << agent_->id() << "\nsolves: " << s.solves
      << "\nplans_accepted: " << s.controller.accepted << "\nplans_failed: " << s.controller.failed
      << "\nplans_late: " << s.controller.late << "\noverruns: " << overruns_
      << "\ndeadline_stops: " << s.deadline_stops << "\nplans_published: " << published_
      << "\nplans_received: " << s.plans_received << "\nplans_rejected: " << s.plans_rejected
      << "\nplans_off_time: " << plans_off_time_ << "\nplans_impostor: " << impostors
      << "\nplans_unknown_id: " << unknown << "\nplans_wrong_partition: " << wrong_partition
      << "\nplans_old: " << plans_old_
      << "\nstates_rejected: " << states_rejected
      << "\nfailsafe_cycles: " << failsafe_cycles_
      << "\nfailsafe_coast_cycles: " << s.controller.coast_cycles
      << "\nfailsafe_plans_dropped: " << s.controller.plans_dropped
      << "\nfailsafe_resumes: " << s.controller.resumes
      << "\nfailsafe_plans_resumed: " << s.controller.plans_resumed
      << "\nanswers_dropped: " << s.controller.answers_dropped
      << "\nfallback_plans_shared: " << s.fallback_plans << "\nsolve_wall_max: " << s.solve_wall_max
      << "\nsolve_wall_mean: " << (s.solves ? s.solve_wall_sum / s.solves : 0.0)
      << "\nplans_held_back: " << plans_held_back_ << "\nplan_copies_dropped: "
      << plan_copies_dropped_ << "\nsamples_sent: " << samples_sent_ << "\npeers:\n";
    for (const PeerLink& l : peers_.links()) {
      o << "  " << l.id << ": {received: " << l.received << ", missed: " << l.missed
        << ", loss: " << l.loss() << ", out_of_order: " << l.out_of_order
        << ", plans: " << l.plans << ", plans_missed: " << l.plans_missed
        << ", plan_loss: " << l.plan_loss() << "}\n";
    }
    run_.write_file("summary.yaml", o.str());
  }
  print_summary();
  return rc;
}

}  // namespace

int run_agent(const AgentOptions& options, const std::atomic<bool>& stop) {
  AgentNode node(options, stop);
  return node.run();
}

}  // namespace wingswarm::agent
