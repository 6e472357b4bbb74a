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
#include <filesystem>
#include <sstream>
#include <thread>

#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"
#include "lab_io.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/rc/gateway_settings.hpp"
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
std::uint32_t relay_micros() {  // the relay's free-running u32 microsecond counter
  return static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        SteadyClock::now().time_since_epoch())
                                        .count());
}

// The lab's devices (--io lab) and what they count. The relays run on a thread of their own, as
// the real ones are boards of their own: a stall of the world's loop (a flush, the machine's
// load) must not stop their acknowledgements, which the gateways' ack-loss failsafe watches.
struct Lab {
  LabSettings settings;
  std::unique_ptr<MotiveServer> motive;
  std::vector<rc::LinkState> relay_state;          // last seen, for events
  std::vector<bool> restarted, closed;             // faults done
  std::uint64_t frames_paused = 0;                 // frames not sent: the stream stopped
  std::mutex relay_mutex;                          // guards the relays and relay_rows
  std::vector<std::unique_ptr<RelayLink>> relays;  // index = plane id - 1
  std::vector<std::vector<double>> relay_rows;     // relay.csv rows not yet written
  std::atomic<bool> relays_stop{false};
  std::thread relay_thread;

  // Polls every relay each millisecond until stopped; rows stamped on the swarm clock.
  void run_relays(double epoch) {
    while (!relays_stop.load()) {
      {
        std::lock_guard<std::mutex> lock(relay_mutex);
        const std::uint32_t now_us = relay_micros();
        const double now = system_seconds() - epoch;
        for (auto& relay : relays) {
          for (const RelayFrame& f : relay->poll(now_us)) {
            const core::ActuatorCommand c = relay->channel_map().command(f.pulses);
            std::vector<double> row = {now, static_cast<double>(relay->plane()),
                                       static_cast<double>(f.state)};
            for (std::size_t ch = 0; ch < rc::kMaxChannels; ++ch) {
              row.push_back(ch < f.count ? static_cast<double>(f.pulses[ch]) : 0.0);
            }
            for (double v : {c.aileron, c.elevator, c.rudder, c.throttle}) row.push_back(v);
            relay_rows.push_back(std::move(row));
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  ~Lab() {
    relays_stop.store(true);
    if (relay_thread.joinable()) relay_thread.join();
  }
};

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
  int ready_agents() const;  // with mutex_ held
  bool hold_for_launch();  // --io lab: wait_until_ready with the planes in their throwers' hands
  void publish_states(double flown);  // flown: time since the start [s]
  bool hidden(int i, double flown) const;
  // --io lab: the frame of every body to the mocap gateway; the relays' bytes, each step.
  void stream_frame(double t, double flown);
  void poll_lab(double flown);
  void apply_relays(double t, double flown, double period);
  void on_state(const msg::State& m);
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
  std::unique_ptr<Lab> lab_;
  std::uint64_t states_rejected_ = 0;  // --io lab: unreadable states from the mocap gateway
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<dds::Writer<msg::StatePubSubType>> state_writer_;
  std::unique_ptr<dds::Writer<msg::ClockPubSubType>> clock_writer_;
  // One reader per plane and topic, of that plane's partition.
  std::vector<std::unique_ptr<dds::Reader<msg::CommandPubSubType>>> command_readers_;
  std::vector<std::unique_ptr<dds::Reader<msg::StatusPubSubType>>> status_readers_;
  std::vector<std::unique_ptr<dds::Reader<msg::TrajectoryPubSubType>>> plan_readers_;
  std::unique_ptr<dds::Reader<msg::StatePubSubType>> state_reader_;  // --io lab: recorded only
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
  if (o.io == WorldIo::kLab) {
    if (lockstep_) throw std::invalid_argument("--io lab flies in real time only (--clock real)");
    if (o.lab_file.empty()) throw std::invalid_argument("--io lab needs --lab FILE");
    if (o.out_dir.empty() && o.pty_dir.empty()) {
      throw std::invalid_argument("--io lab needs --out DIR or --pty-dir DIR (where the ptys are)");
    }
    lab_ = std::make_unique<Lab>();
    lab_->settings = load_lab_settings(o.lab_file);
    if (o.launch_hold >= 0.0) lab_->settings.launch_hold = o.launch_hold;
    const int n = config_.scenario.planes;
    std::vector<mocap::natnet::RigidBodyDescription> bodies;
    const std::filesystem::path ptys = o.pty_dir.empty()
                                           ? std::filesystem::path(o.out_dir) / "ptys"
                                           : std::filesystem::path(o.pty_dir);
    std::ostringstream lab_yaml;
    lab_yaml << "lab_file: " << lab_->settings.file << "\nnatnet_command_port: "
             << lab_->settings.natnet.command_port << "\nrelays:\n";
    for (int id = 1; id <= n; ++id) {
      const auto it = std::find_if(
          lab_->settings.relays.begin(), lab_->settings.relays.end(),
          [id](const LabSettings::Relay& r) { return static_cast<int>(r.plane) == id; });
      if (it == lab_->settings.relays.end()) {
        throw std::invalid_argument(lab_->settings.file + ": relays: no relay for plane " +
                                    std::to_string(id) + " of the scenario's " +
                                    std::to_string(n));
      }
      const rc::GatewaySettings gateway = rc::load_gateway_settings(it->rc_gateway);
      const std::string link = (ptys / ("plane" + std::to_string(id))).string();
      lab_->relays.push_back(std::make_unique<RelayLink>(static_cast<core::AgentId>(id), link,
                                                         gateway.calibration, gateway.policy()));
      bodies.push_back({"Plane" + std::to_string(id), id, -1, {}});
      lab_yaml << "  - {plane: " << id << ", pty: " << link << ", rc_gateway: " << it->rc_gateway
               << "}\n";
    }
    lab_->relay_state.assign(static_cast<std::size_t>(n), rc::LinkState::kDisarmed);
    lab_->restarted.assign(o.natnet_restarts.size(), false);
    lab_->closed.assign(o.pty_closes.size(), false);
    const double epoch = o.epoch;
    lab_->motive = std::make_unique<MotiveServer>(lab_->settings.natnet, bodies,
                                                  [epoch] { return system_seconds() - epoch; });
    lab_->relay_thread = std::thread([lab = lab_.get(), epoch] { lab->run_relays(epoch); });
    run_.write_file("lab.yaml", lab_yaml.str());
    run_.open_csv("natnet_frames", {"t_true", "t_sent", "frame", "plane", "x_M", "y_M", "z_M",
                                    "qx", "qy", "qz", "qw", "tracked"});
    run_.open_csv("relay", {"t", "plane", "state", "ch1", "ch2", "ch3", "ch4", "ch5", "ch6",
                            "ch7", "ch8", "aileron", "elevator", "rudder", "throttle"});
    run_.open_csv("lab_states", {"t_receipt", "plane", "stamp", "frame", "quality", "x", "y", "z",
                                 "roll", "pitch", "yaw", "vx_W", "vy_W", "vz_W", "wx_B", "wy_B",
                                 "wz_B"});
    std::printf("wingswarm-world: lab: NatNet on %s:%u (%s), %d relay pty(s) in %s\n",
                lab_->settings.natnet.address.c_str(), lab_->motive->command_port(),
                lab_->settings.natnet.multicast ? "multicast" : "unicast", n,
                ptys.string().c_str());
    std::fflush(stdout);
  }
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
  if (lab_) {
    state_reader_ = std::make_unique<dds::Reader<msg::StatePubSubType>>(
        *participant_, dds::topics::kState, dds::profiles::kState,
        [this](const msg::State& m, const fdds::SampleInfo&) { on_state(m); });
  } else {
    state_writer_ = std::make_unique<dds::Writer<msg::StatePubSubType>>(
        *participant_, dds::topics::kState,
        lockstep_ ? dds::profiles::kLockstepState : dds::profiles::kState);
  }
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

void WorldNode::on_state(const msg::State& m) {
  const double now = system_seconds() - options_.epoch;
  std::string why;
  const std::optional<core::MeasuredState> s = dds::from_msg(m, &why);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!s || s->agent_id < 1 || s->agent_id > agents_.size()) {
    ++states_rejected_;
    return;
  }
  std::vector<double> row = {now, static_cast<double>(s->agent_id), s->stamp,
                             static_cast<double>(s->frame_number),
                             static_cast<double>(s->quality)};
  for (int a = 0; a < 3; ++a) row.push_back(s->p_W(a));
  for (int a = 0; a < 3; ++a) row.push_back(s->euler_zyx(a));
  for (int a = 0; a < 3; ++a) row.push_back(s->v_W(a));
  for (int a = 0; a < 3; ++a) row.push_back(s->w_B(a));
  run_.row("lab_states", row);
}

bool WorldNode::hidden(int i, double flown) const {
  return std::any_of(options_.dropouts.begin(), options_.dropouts.end(),
                     [&](const WorldOptions::Dropout& d) {
                       return d.plane == i + 1 && flown >= d.start && flown < d.start + d.duration;
                     });
}

void WorldNode::stream_frame(double t, double flown) {
  for (std::size_t k = 0; k < options_.natnet_restarts.size(); ++k) {
    if (!lab_->restarted[k] && flown >= options_.natnet_restarts[k]) {
      lab_->restarted[k] = true;
      lab_->motive->restart();
      std::printf("wingswarm-world: lab: Motive restarts %.2f s into the flight (frame counter "
                  "reset)\n", flown);
      std::fflush(stdout);
    }
  }
  const bool paused = std::any_of(options_.natnet_pauses.begin(), options_.natnet_pauses.end(),
                                  [&](const WorldOptions::Pause& p) {
                                    return flown >= p.start && flown < p.start + p.duration;
                                  });
  if (paused) {
    ++lab_->frames_paused;
    return;
  }
  std::vector<mocap::natnet::RigidBodyPose> bodies;
  for (int i = 0; i < world_.planes(); ++i) {
    const core::MeasuredState& m = world_.measurement(i);
    const bool tracked = !world_.down(i) && !hidden(i, flown);
    bodies.push_back(motive_rigid_body(static_cast<std::int32_t>(m.agent_id), m.p_W,
                                       core::rotation_matrix(m.euler_zyx), tracked));
  }
  const double sent = system_seconds() - options_.epoch;
  const std::int32_t frame = lab_->motive->send_frame(t, bodies);
  for (const auto& b : bodies) {
    run_.row("natnet_frames", {t, sent, static_cast<double>(frame), static_cast<double>(b.id),
                               b.position[0], b.position[1], b.position[2], b.quaternion[0],
                               b.quaternion[1], b.quaternion[2], b.quaternion[3],
                               b.tracking_valid() ? 1.0 : 0.0});
  }
}

void WorldNode::poll_lab(double flown) {
  lab_->motive->poll();
  std::lock_guard<std::mutex> lock(lab_->relay_mutex);
  for (std::size_t k = 0; k < options_.pty_closes.size(); ++k) {
    const auto& cut = options_.pty_closes[k];
    if (!lab_->closed[k] && flown >= cut.at && cut.plane >= 1 &&
        cut.plane <= static_cast<int>(lab_->relays.size())) {
      lab_->closed[k] = true;
      lab_->relays[static_cast<std::size_t>(cut.plane - 1)]->close();
      std::printf("wingswarm-world: lab: plane %d's serial line closed %.2f s into the flight\n",
                  cut.plane, flown);
      std::fflush(stdout);
    }
  }
  for (const auto& row : lab_->relay_rows) run_.row("relay", row);
  lab_->relay_rows.clear();
}

void WorldNode::apply_relays(double t, double flown, double period) {
  std::lock_guard<std::mutex> lock(lab_->relay_mutex);
  for (std::size_t i = 0; i < lab_->relays.size(); ++i) {
    const RelayLink& relay = *lab_->relays[i];
    const rc::LinkState state = relay.state();
    if (state != lab_->relay_state[i] && state == rc::LinkState::kFailsafe) {
      world_.event(t, static_cast<core::AgentId>(i + 1), 0, Event::kFailsafe, flown);
    }
    lab_->relay_state[i] = state;
    // The throw: until its relay first arms, a plane flies its launch trim (for launch_hold).
    if (relay.ever_armed() || flown >= lab_->settings.launch_hold) {
      world_.apply(static_cast<int>(i), relay.output(), period);
    }
    world_.log_truth(static_cast<int>(i), t);
  }
}

int WorldNode::ready_agents() const {
  int ready = 0;
  for (const AgentInbox& a : agents_) ready += a.status && a.status->ready() ? 1 : 0;
  return ready;
}

bool WorldNode::hold_for_launch() {
  // Motive streams the planes, still at their launch poses, while the agents start and the RC
  // links come up: each agent sees its plane before the launch and commands it disarmed
  // (passive), which its rc_gateway needs before it arms. The flight starts prelaunch seconds
  // after every agent is ready.
  const double give_up = steady_seconds() + options_.ready_timeout;
  double ready_since = options_.wait_for_agents ? -1.0 : steady_seconds();
  const auto period = std::chrono::duration_cast<SteadyClock::duration>(
      std::chrono::duration<double>(1.0 / config_.world.mocap_rate));
  auto next = SteadyClock::now();
  while (!stop_.load()) {
    std::this_thread::sleep_until(next);
    next += period;
    if (SteadyClock::now() > next) next = SteadyClock::now() + period;
    const double now = system_seconds() - options_.epoch;
    world_.measure(now);
    stream_frame(now, -1.0);
    poll_lab(-1.0);
    int ready = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready = ready_agents();
    }
    if (ready_since < 0.0 && ready == static_cast<int>(agents_.size())) {
      ready_since = steady_seconds();
    }
    if (ready_since >= 0.0 && steady_seconds() - ready_since >= lab_->settings.prelaunch) {
      return true;
    }
    if (ready_since < 0.0 && steady_seconds() > give_up) {
      std::fprintf(stderr, "wingswarm-world: %d of %zu agents ready after %.0f s\n", ready,
                   agents_.size(), options_.ready_timeout);
      return false;
    }
  }
  return false;
}

bool WorldNode::wait_until_ready() {
  if (lab_) return hold_for_launch();
  if (!options_.wait_for_agents) return true;
  const double give_up = steady_seconds() + options_.ready_timeout;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_.load()) {
    const int ready = ready_agents();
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
    if (!hidden(i, flown)) state_writer_->write(dds::to_msg(world_.measurement(i)));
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
    if (lab_) poll_lab(t - t_start);
    if (k % world_.mocap_every() == 0) {
      world_.measure(t);
      if (lab_) {
        stream_frame(t, t - t_start);
      } else {
        publish_states(t - t_start);
      }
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
      } else if (lab_) {
        apply_relays(t, t - t_start, period);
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
  // Give the reliable writers a moment to deliver the end of the flight. The lab keeps its ptys
  // open a while longer: its rc_gateways are stopped first (a closed line is their error).
  std::this_thread::sleep_for(std::chrono::milliseconds(lockstep_ ? 300 : lab_ ? 1000 : 50));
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
    << "\nsecurity: " << (options_.security.enabled() ? "on" : "off")
    << "\nio: " << (lab_ ? "lab" : "dds");
  if (lab_) {
    const MotiveCounters& m = lab_->motive->counters();
    o << "\nlab:\n  natnet_frames: " << m.frames << "\n  natnet_frames_paused: "
      << lab_->frames_paused << "\n  natnet_connects: " << m.connects
      << "\n  natnet_model_requests: " << m.model_requests << "\n  natnet_echoes: " << m.echoes
      << "\n  natnet_keepalives: " << m.keepalives << "\n  natnet_malformed: " << m.malformed
      << "\n  natnet_unrecognized: " << m.unrecognized << "\n  natnet_restarts: " << m.restarts
      << "\n  states_rejected: " << states_rejected_ << "\n  relays:\n";
    std::lock_guard<std::mutex> relay_lock(lab_->relay_mutex);
    for (const auto& r : lab_->relays) {
      const rc::MspDecoderStats& d = r->decoder_stats();
      o << "    - {plane: " << r->plane() << ", frames: " << r->stats().frames_applied
        << ", acks: " << r->stats().acks_sent << ", clamped: " << r->stats().clamped
        << ", garbage_bytes: " << d.garbage_bytes << ", crc_errors: " << d.crc_errors
        << ", rejected: " << d.rejected << ", failsafe_events: " << r->failsafe_events()
        << ", ever_armed: " << (r->ever_armed() ? "true" : "false")
        << ", line_open: " << (r->open() ? "true" : "false") << "}\n";
    }
  }
  o << "\nplanes_detail:\n";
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
