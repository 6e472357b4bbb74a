#include "world_node.hpp"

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
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"
#include "world.hpp"

namespace wingswarm::sim {
namespace {

namespace fdds = eprosima::fastdds::dds;
using SteadyClock = std::chrono::steady_clock;

double steady_seconds() {
  return std::chrono::duration<double>(SteadyClock::now().time_since_epoch()).count();
}
double system_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// What the agents said, per plane (index = id - 1).
struct AgentInbox {
  std::optional<core::ActuatorCommand> command;  // newest
  double command_received = -1e9;                // steady time [s]
  std::optional<msg::Status> status;             // newest
};

class WorldNode {
 public:
  WorldNode(const WorldOptions& o, const std::atomic<bool>& stop);
  int run();

 private:
  // Samples of plane `plane`'s partition (access control admits only that plane's agent there).
  void on_command(const msg::Command& m, const fdds::SampleInfo& info, std::uint32_t plane);
  void on_status(const msg::Status& m, std::uint32_t plane);
  void on_plan(const msg::Trajectory& m, std::uint32_t plane);
  bool wait_until_ready();
  void publish_states(double flown);  // flown: time since the start [s]
  void progress(double t, double t_end);
  void write_summary(double flown, double wall);

  const WorldOptions& options_;
  const std::atomic<bool>& stop_;
  agent::SwarmConfig config_;
  core::FlightModel nominal_;
  RunFolder run_;
  World world_;
  bool lockstep_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<AgentInbox> agents_;
  std::vector<bool> active_;           // lockstep: still answering
  std::vector<int> rc_state_;          // 0 armed, 1 hold, 2 failsafe (real time)
  std::uint64_t commands_rejected_ = 0, statuses_rejected_ = 0;
  std::uint64_t samples_wrong_partition_ = 0;  // a plane's partition carrying another id
  std::map<std::uint32_t, std::set<fdds::InstanceHandle_t>> command_writers_;  // per plane
  std::map<std::uint32_t, std::pair<std::uint32_t, double>> latest_plan_;  // plane -> (number, stamp)
  double progress_printed_ = -1e9;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<msg::StatePubSubType>> state_writer_;
  std::unique_ptr<dds::Writer<msg::ClockPubSubType>> clock_writer_;
  // One reader per plane and topic, of that plane's partition.
  std::vector<std::unique_ptr<dds::Reader<msg::CommandPubSubType>>> command_readers_;
  std::vector<std::unique_ptr<dds::Reader<msg::StatusPubSubType>>> status_readers_;
  std::vector<std::unique_ptr<dds::Reader<msg::TrajectoryPubSubType>>> plan_readers_;
};

agent::SwarmConfig load(const WorldOptions& o) {
  agent::SwarmConfig c = agent::load_swarm_config(o.config_file);
  for (const std::string& s : o.sets) agent::set_field(&c, s);
  c.validate();
  return c;
}

WorldNode::WorldNode(const WorldOptions& o, const std::atomic<bool>& stop)
    : options_(o),
      stop_(stop),
      config_(load(o)),
      nominal_(core::load_aircraft(config_.aircraft_file)),
      run_(o.out_dir.empty() ? RunFolder() : RunFolder(o.out_dir)),
      world_(config_, nominal_, run_.enabled() ? &run_ : nullptr),
      lockstep_(o.clock == WorldClock::kLockstep),
      agents_(static_cast<std::size_t>(config_.scenario.planes)),
      active_(static_cast<std::size_t>(config_.scenario.planes), true),
      rc_state_(static_cast<std::size_t>(config_.scenario.planes), 0) {
  if (!(o.hold_after > 0.0 && o.failsafe_after > o.hold_after)) {
    throw std::invalid_argument("RC timings: need 0 < hold_after < failsafe_after");
  }
  run_.write_file("config.yaml", agent::to_yaml(config_));
  run_.open_csv("status", {"t", "plane", "mode", "state_quality", "solve_time", "iterations",
                           "solver_result", "attempt", "plan_age", "solves", "deadline_misses",
                           "plans_published", "samples_rejected", "failsafe_cycles", "peers_seen",
                           "min_separation"});
  run_.open_csv("plan_latency", {"t_receipt", "plane", "sequence", "latency"});
  dds::ParticipantSettings ps;
  ps.domain_id = o.domain;
  ps.name = "wingswarm-world";
  ps.qos_file = o.qos_file;
  ps.profile = o.profile;
  ps.initial_peers = o.peers;
  ps.partition = dds::kWorldPartition;
  ps.security = o.security;
  if (ps.security.enabled() && ps.security.identity.empty()) ps.security.identity = "sim_world";
  participant_ = std::make_unique<dds::Participant>(ps);
  state_writer_ = std::make_unique<dds::Writer<msg::StatePubSubType>>(
      *participant_, dds::topics::kState,
      lockstep_ ? dds::profiles::kLockstepState : dds::profiles::kState);
  if (lockstep_) {
    clock_writer_ = std::make_unique<dds::Writer<msg::ClockPubSubType>>(
        *participant_, dds::topics::kClock, dds::profiles::kClock);
  }
  for (std::uint32_t plane = 1; plane <= agents_.size(); ++plane) {
    const std::string partition = dds::plane_partition(plane);
    command_readers_.push_back(std::make_unique<dds::Reader<msg::CommandPubSubType>>(
        *participant_, dds::topics::kCommand,
        lockstep_ ? dds::profiles::kLockstepCommand : dds::profiles::kCommand,
        [this, plane](const msg::Command& m, const fdds::SampleInfo& info) {
          on_command(m, info, plane);
        },
        partition));
    status_readers_.push_back(std::make_unique<dds::Reader<msg::StatusPubSubType>>(
        *participant_, dds::topics::kStatus,
        lockstep_ ? dds::profiles::kLockstepStatus : dds::profiles::kStatus,
        [this, plane](const msg::Status& m, const fdds::SampleInfo&) { on_status(m, plane); },
        partition));
    plan_readers_.push_back(std::make_unique<dds::Reader<msg::TrajectoryPubSubType>>(
        *participant_, dds::topics::kTrajectory,
        lockstep_ ? dds::profiles::kLockstepTrajectory : dds::profiles::kTrajectory,
        [this, plane](const msg::Trajectory& m, const fdds::SampleInfo&) { on_plan(m, plane); },
        partition));
  }
}

void WorldNode::on_command(const msg::Command& m, const fdds::SampleInfo& info,
                           std::uint32_t plane) {
  std::string why;
  const std::optional<core::ActuatorCommand> c = dds::from_msg(m, &why);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!c || c->agent_id < 1 || c->agent_id > agents_.size()) {
    ++commands_rejected_;
    return;
  }
  if (c->agent_id != plane) {
    ++samples_wrong_partition_;
    return;
  }
  command_writers_[plane].insert(info.publication_handle);
  AgentInbox& a = agents_[c->agent_id - 1];
  if (a.command && c->stamp < a.command->stamp) return;  // reordered, older
  a.command = *c;
  a.command_received = steady_seconds();
  changed_.notify_all();
}

void WorldNode::on_status(const msg::Status& m, std::uint32_t plane) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (m.agent_id() < 1 || m.agent_id() > agents_.size() ||
      !std::isfinite(dds::from_msg_time(m.stamp()))) {
    ++statuses_rejected_;
    return;
  }
  if (m.agent_id() != plane) {
    ++samples_wrong_partition_;
    return;
  }
  AgentInbox& a = agents_[m.agent_id() - 1];
  if (a.status && dds::from_msg_time(m.stamp()) < dds::from_msg_time(a.status->stamp())) return;
  a.status = m;
  if (!lockstep_ || dds::from_msg_time(m.stamp()) > 0.0) {  // lockstep: the flight's only
    run_.row("status", {dds::from_msg_time(m.stamp()), static_cast<double>(m.agent_id()),
                        static_cast<double>(m.mode()), static_cast<double>(m.state_quality()),
                        m.solve_time(), static_cast<double>(m.iterations()),
                        static_cast<double>(m.solver_result()), static_cast<double>(m.attempt()),
                        m.plan_age(), static_cast<double>(m.solves()),
                        static_cast<double>(m.deadline_misses()),
                        static_cast<double>(m.plans_published()),
                        static_cast<double>(m.samples_rejected()),
                        static_cast<double>(m.failsafe_cycles()),
                        static_cast<double>(m.peers_seen()), m.min_separation()});
  }
  changed_.notify_all();
}

void WorldNode::on_plan(const msg::Trajectory& m, std::uint32_t plane) {
  if (lockstep_ || m.agent_id() != plane) return;  // virtual time: no latency to measure
  const double now = system_seconds() - options_.epoch;
  const double stamp = dds::from_msg_time(m.stamp());
  std::lock_guard<std::mutex> lock(mutex_);
  // The first copy of each plan to arrive (agents send each plan more than once, plan_copies).
  auto& last = latest_plan_[m.agent_id()];
  if (last.first == m.plan_number() && last.second == stamp) return;
  last = {m.plan_number(), stamp};
  if (std::isfinite(stamp)) {
    run_.row("plan_latency", {now, static_cast<double>(m.agent_id()),
                              static_cast<double>(m.plan_number()), now - stamp});
  }
}

bool WorldNode::wait_until_ready() {
  const double give_up = steady_seconds() + options_.ready_timeout;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_.load()) {
    int ready = 0;
    for (const AgentInbox& a : agents_) ready += a.status && a.status->ready() ? 1 : 0;
    if (ready == static_cast<int>(agents_.size())) return true;
    if (steady_seconds() > give_up) {
      std::fprintf(stderr, "wingswarm-world: %d of %zu agents ready after %.0f s\n", ready,
                   agents_.size(), options_.ready_timeout);
      return false;
    }
    changed_.wait_for(lock, std::chrono::milliseconds(100));
  }
  return false;
}

void WorldNode::publish_states(double flown) {
  for (int i = 0; i < world_.planes(); ++i) {
    const bool hidden = std::any_of(options_.dropouts.begin(), options_.dropouts.end(),
                                    [&](const WorldOptions::Dropout& d) {
                                      return d.plane == i + 1 && flown >= d.start &&
                                             flown < d.start + d.duration;
                                    });
    if (!hidden) state_writer_->write(dds::to_msg(world_.measurement(i)));
  }
}

void WorldNode::progress(double t, double t_end) {
  const double now = steady_seconds();
  if (now - progress_printed_ < 1.0) return;
  progress_printed_ = now;
  std::printf("wingswarm-world: t = %.1f of %.1f s\n", t, t_end);
  std::fflush(stdout);
  std::lock_guard<std::mutex> lock(mutex_);  // the readers' callbacks write rows too
  run_.flush();
}

int WorldNode::run() {
  const double wall0 = steady_seconds();
  const double dt = world_.step();
  const double period = config_.agent.controller.control_period;
  const int control_every = static_cast<int>(std::lround(period / dt));
  const long steps = std::lround(config_.scenario.duration / dt);
  std::printf("wingswarm-world: %d plane(s), %.1f s, %s clock; waiting for the agents\n",
              world_.planes(), config_.scenario.duration, lockstep_ ? "lockstep" : "real-time");
  std::fflush(stdout);
  if (!wait_until_ready()) {
    if (stop_.load()) return 0;
    return 2;
  }
  std::printf("wingswarm-world: every agent ready, flying\n");
  std::fflush(stdout);
  const auto step = std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(dt));
  auto next = SteadyClock::now();
  const double t_start = lockstep_ ? 0.0 : system_seconds() - options_.epoch;
  const double flying_since = steady_seconds();
  std::vector<std::uint64_t> published(agents_.size(), 0);
  long k = 0;
  double t = 0.0;
  for (; k <= steps && !stop_.load(); ++k) {
    if (lockstep_) {
      t = dt * static_cast<double>(k);
    } else {
      std::this_thread::sleep_until(next);
      next += step;
      t = t_start + dt * static_cast<double>(k);
    }
    if (k % world_.mocap_every() == 0) {
      world_.measure(t);
      publish_states(t - t_start);
    }
    const bool control_tick = k % control_every == 0 && k >= world_.mocap_every();
    if (control_tick) {
      if (lockstep_) {
        msg::Clock tick;
        tick.clock(dds::to_msg_time(t));
        tick.step(static_cast<std::uint64_t>(k));
        tick.step_size(dt);
        tick.plans_published(std::vector<std::uint64_t>(published.begin(), published.end()));
        tick.finished(false);
        clock_writer_->write(tick);
        // Every active agent's answer: its status and command stamped t.
        std::unique_lock<std::mutex> lock(mutex_);
        for (std::size_t i = 0; i < agents_.size(); ++i) {
          if (!active_[i]) continue;
          const auto answered = [&] {
            const AgentInbox& a = agents_[i];
            return stop_.load() ||
                   (a.command && std::abs(a.command->stamp - t) < 1e-6 && a.status &&
                    std::abs(dds::from_msg_time(a.status->stamp()) - t) < 1e-6);
          };
          const double give_up = steady_seconds() + options_.lockstep_timeout;
          while (!answered() && steady_seconds() < give_up) {
            changed_.wait_for(lock, std::chrono::milliseconds(50));  // a signal notifies nothing
          }
          if (!answered()) {
            const AgentInbox& a = agents_[i];
            std::fprintf(stderr, "wingswarm-world: agent %zu did not answer t = %.3f within %.0f s"
                         " (newest command %.3f, status %.3f): dropped, its plane fails safe\n",
                         i + 1, t, options_.lockstep_timeout, a.command ? a.command->stamp : -1.0,
                         a.status ? dds::from_msg_time(a.status->stamp()) : -1.0);
            active_[i] = false;
            world_.event(t, static_cast<core::AgentId>(i + 1), 0, Event::kFailsafe, 0.0);
          }
        }
        for (std::size_t i = 0; i < agents_.size(); ++i) {
          if (agents_[i].status) published[i] = agents_[i].status->plans_published();
          core::ActuatorCommand c;
          c.agent_id = static_cast<core::AgentId>(i + 1);
          if (active_[i] && agents_[i].command) c = *agents_[i].command;  // else: cut
          world_.apply(static_cast<int>(i), c, period);
          world_.log_truth(static_cast<int>(i), t);
        }
      } else {
        std::lock_guard<std::mutex> lock(mutex_);
        const double now = steady_seconds();
        for (std::size_t i = 0; i < agents_.size(); ++i) {
          const AgentInbox& a = agents_[i];
          // The RC failsafe at both ends: fresh -> armed, then hold, then cut. Until a plane's
          // first command it flies its throw (launch trim), as long as a hold would last.
          const double age = now - (a.command ? a.command_received : flying_since);
          const int state = age < options_.hold_after ? 0 : age < options_.failsafe_after ? 1 : 2;
          if (state == 2 && rc_state_[i] != 2) {
            world_.event(t, static_cast<core::AgentId>(i + 1), 0, Event::kFailsafe, age);
          }
          rc_state_[i] = state;
          if (state == 2) {
            core::ActuatorCommand cut;  // throttle off, surfaces neutral
            cut.agent_id = static_cast<core::AgentId>(i + 1);
            world_.apply(static_cast<int>(i), cut, period);
          } else if (a.command) {
            world_.apply(static_cast<int>(i), *a.command, period);
          }
          world_.log_truth(static_cast<int>(i), t);
        }
      }
    }
    world_.check(t, control_tick);
    if (k < steps) world_.integrate();
    progress(t - t_start, config_.scenario.duration);
  }
  if (lockstep_) {
    msg::Clock end;
    end.clock(dds::to_msg_time(t));
    end.step(static_cast<std::uint64_t>(k));
    end.step_size(dt);
    end.finished(true);
    clock_writer_->write(end);
  }
  write_summary(t - t_start, steady_seconds() - wall0);
  // Give the reliable writers a moment to deliver the end of the flight.
  std::this_thread::sleep_for(std::chrono::milliseconds(lockstep_ ? 300 : 50));
  return 0;
}

void WorldNode::write_summary(double flown, double wall) {
  const WorldTotals w = world_.totals();
  auto finite = [](double v) { return std::isfinite(v) ? v : -1.0; };
  std::lock_guard<std::mutex> lock(mutex_);  // the readers' counters and rows
  std::ostringstream o;
  o.precision(8);
  o << "scenario: " << config_.scenario.name << "\nplanes: " << config_.scenario.planes
    << "\nseed: " << config_.seed << "\nclock: " << (lockstep_ ? "lockstep" : "real")
    << "\nduration: " << flown << "\nwall_time: " << wall
    << "\nmin_distance: " << finite(w.min_distance) << "\nmean_closest_pair: " << w.mean_closest_pair
    << "\nmin_box_distance: " << finite(w.min_box_distance)
    << "\nmin_part_distance: " << finite(w.min_part_distance) << "\ncollisions: " << w.collisions
    << "\nhull_contacts: " << w.hull_contacts << "\npair_crossings: " << w.pair_crossings
    << "\ncommands_rejected: " << commands_rejected_ << "\nstatuses_rejected: " << statuses_rejected_
    << "\nsamples_wrong_partition: " << samples_wrong_partition_
    << "\nsecurity: " << (options_.security.enabled() ? "on" : "off") << "\nplanes_detail:\n";
  for (int i = 0; i < world_.planes(); ++i) {
    o << "  - id: " << i + 1 << "\n    altitude_violations: " << world_.fence(i).altitude_violations()
      << "\n    geofence_violations: " << world_.fence(i).horizontal_violations()
      << "\n    time_outside: " << world_.fence(i).time_outside()
      << "\n    down: " << (world_.down(i) ? "true" : "false")
      << "\n    command_writers: " << command_writers_[static_cast<std::uint32_t>(i + 1)].size()
      << "\n";
  }
  run_.flush();
  run_.write_file("world_summary.yaml", o.str());
  std::printf("wingswarm-world: flew %.1f s in %.1f s; collisions %llu, minimum distance %.3f m\n",
              flown, wall, static_cast<unsigned long long>(w.collisions), w.min_distance);
  std::fflush(stdout);
}

}  // namespace

int run_world(const WorldOptions& options, const std::atomic<bool>& stop) {
  WorldNode node(options, stop);
  return node.run();
}

}  // namespace wingswarm::sim
