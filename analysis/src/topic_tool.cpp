#include "topic_tool.hpp"

#include <wingswarm/msg/ClockPubSubTypes.h>
#include <wingswarm/msg/CommandPubSubTypes.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>
#include <wingswarm/msg/StatePubSubTypes.h>
#include <wingswarm/msg/StatusPubSubTypes.h>
#include <wingswarm/msg/TrajectoryPubSubTypes.h>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "run_folder_reader.hpp"
#include "wingswarm/agent/run_folder.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/frames.hpp"
#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/participant.hpp"

namespace wingswarm::analysis {

namespace fdds = eprosima::fastdds::dds;
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// One table of fields per message type: the readable line and the CSV row come from it.

struct Field {
  std::string name;
  std::string csv;   // a number, as the run folder writes numbers
  std::string text;  // for a person: the same number, or a code's name
};
using Fields = std::vector<Field>;

std::string number(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, std::abs(v) < 1e4 ? "%.9g" : "%.16g", v);
  return buffer;
}

void add(Fields& f, const std::string& name, double v) {
  f.push_back({name, number(v), number(v)});
}
void add_code(Fields& f, const std::string& name, int code, const char* const* names, int n) {
  const std::string word = code >= 0 && code < n ? names[code] : "unknown";
  f.push_back({name, std::to_string(code), word + "(" + std::to_string(code) + ")"});
}
// A time that may be "none yet" (negative on the wire).
void add_optional(Fields& f, const std::string& name, double v) {
  f.push_back({name, number(v), v < 0.0 ? std::string("none") : number(v)});
}
void add3(Fields& f, const char* const names[3], const double* v) {
  for (int i = 0; i < 3; ++i) add(f, names[i], v[i]);
}

constexpr const char* kQualities[] = {"valid", "tracking_lost", "rejected_jump", "stale",
                                      "first_frame"};
constexpr const char* kModes[] = {"passive", "tracking", "fallback", "failsafe"};
constexpr const char* kResults[] = {"solved",          "acceptable", "infeasible",
                                    "budget_exceeded", "failed",     "not_run"};
constexpr const char* kAttempts[] = {"none", "warm", "relaxed", "cold", "first"};
constexpr const char* kLinkStates[] = {"disarmed", "armed", "hold", "failsafe"};

double seconds(const msg::Time& t) { return dds::from_msg_time(t); }

Fields fields(const msg::State& m) {
  Fields f;
  add(f, "stamp", seconds(m.stamp()));
  add(f, "agent_id", m.agent_id());
  add(f, "frame_number", static_cast<double>(m.frame_number()));
  static const char* const p[3] = {"x", "y", "z"};
  static const char* const e[3] = {"roll", "pitch", "yaw"};
  static const char* const v[3] = {"vx_W", "vy_W", "vz_W"};
  static const char* const w[3] = {"wx_B", "wy_B", "wz_B"};
  add3(f, p, m.position().data());
  add3(f, e, m.euler_zyx().data());
  add3(f, v, m.velocity_w().data());
  add3(f, w, m.body_rates().data());
  add_code(f, "quality", m.quality(), kQualities, 5);
  return f;
}

Fields fields(const msg::Command& m) {
  Fields f;
  add(f, "stamp", seconds(m.stamp()));
  add(f, "agent_id", m.agent_id());
  add(f, "aileron", m.aileron());
  add(f, "elevator", m.elevator());
  add(f, "rudder", m.rudder());
  add(f, "throttle", m.throttle());
  add(f, "armed", m.armed() ? 1 : 0);
  add_code(f, "mode", m.mode(), kModes, 4);
  return f;
}

Fields fields(const msg::Trajectory& m) {
  Fields f;
  add(f, "stamp", seconds(m.stamp()));
  add(f, "agent_id", m.agent_id());
  add(f, "plan_start", seconds(m.plan_start()));
  add(f, "plan_number", m.plan_number());
  add(f, "send_count", m.send_count());
  add(f, "tube_radius", m.tube_radius());
  add(f, "knots", static_cast<double>(m.knots().size()));
  const bool any = !m.knots().empty();
  const auto& last = any ? m.knots().back() : msg::TrajectoryKnot{};
  const auto& first = any ? m.knots().front() : msg::TrajectoryKnot{};
  add(f, "t_last", last.t());
  static const char* const p0[3] = {"x_first", "y_first", "z_first"};
  static const char* const p1[3] = {"x_last", "y_last", "z_last"};
  const double a[3] = {first.position()[0], first.position()[1], first.position()[2]};
  const double b[3] = {last.position()[0], last.position()[1], last.position()[2]};
  add3(f, p0, a);
  add3(f, p1, b);
  return f;
}

Fields fields(const msg::Status& m) {
  Fields f;
  add(f, "stamp", seconds(m.stamp()));
  add(f, "agent_id", m.agent_id());
  add_code(f, "mode", m.mode(), kModes, 4);
  add_code(f, "state_quality", m.state_quality(), kQualities, 5);
  add(f, "solve_time", m.solve_time());
  add(f, "iterations", m.iterations());
  add_code(f, "solver_result", m.solver_result(), kResults, 6);
  add_code(f, "attempt", m.attempt(), kAttempts, 5);
  add(f, "plan_age", m.plan_age());
  add(f, "solves", static_cast<double>(m.solves()));
  add(f, "deadline_misses", static_cast<double>(m.deadline_misses()));
  add(f, "plans_published", static_cast<double>(m.plans_published()));
  add(f, "samples_rejected", static_cast<double>(m.samples_rejected()));
  add(f, "failsafe_cycles", static_cast<double>(m.failsafe_cycles()));
  add(f, "peers_seen", m.peers_seen());
  add(f, "min_separation", m.min_separation());
  add(f, "ready", m.ready() ? 1 : 0);
  return f;
}

Fields fields(const msg::Clock& m) {
  Fields f;
  add(f, "stamp", seconds(m.clock()));
  add(f, "step", static_cast<double>(m.step()));
  add(f, "step_size", m.step_size());
  add(f, "planes", static_cast<double>(m.plans_published().size()));
  add(f, "finished", m.finished() ? 1 : 0);
  return f;
}

Fields fields(const msg::RcLinkHealth& m) {
  Fields f;
  add(f, "stamp", seconds(m.stamp()));
  add(f, "agent_id", m.agent_id());
  add(f, "frames_sent", static_cast<double>(m.frames_sent()));
  add(f, "frames_acknowledged", static_cast<double>(m.frames_acknowledged()));
  add_optional(f, "round_trip_time", m.round_trip_time());
  add_optional(f, "last_ack_age", m.last_ack_age());
  add_code(f, "link_state", m.link_state(), kLinkStates, 4);
  // The configured channels only (one CSV column each would change with the calibration).
  std::string pulses;
  for (std::size_t i = 0; i < m.channels().size(); ++i) {
    if (i > 0) pulses += ' ';
    pulses += std::to_string(m.channels()[i]);
  }
  f.push_back({"channels", '"' + pulses + '"', "[" + pulses + "]"});
  return f;
}

std::uint32_t key_of(const msg::Clock&) { return 0; }
template <class M>
std::uint32_t key_of(const M& m) {
  return m.agent_id();
}

// ---------------------------------------------------------------------------------------------
// Subscriptions of any topic, typed inside.

struct Sample {
  std::string topic;  // short name
  std::uint32_t key;  // agent id (clock: 0)
  Fields fields;
  double receipt;  // steady time [s]
};
using SampleCallback = std::function<void(const Sample&)>;

double steady_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Subscription {
  virtual ~Subscription() = default;
};

template <class PubSub>
struct TypedSubscription : Subscription {
  using Message = typename PubSub::type;
  TypedSubscription(dds::Participant& p, const std::string& topic, const std::string& name,
                    const std::string& profile, SampleCallback on_sample,
                    std::function<void(const Message&)> on_message)
      : reader(p, topic, profile,
               [name, on_sample = std::move(on_sample), on_message = std::move(on_message)](
                   const Message& m, const fdds::SampleInfo&) {
                 if (on_message) on_message(m);
                 if (on_sample) on_sample({name, key_of(m), fields(m), steady_now()});
               }) {}
  dds::Reader<PubSub> reader;
};

struct TopicEntry {
  const char* name;
  const char* dds_name;
  std::function<std::unique_ptr<Subscription>(dds::Participant&, SampleCallback)> subscribe;
};

template <class PubSub>
TopicEntry entry(const char* name, const char* dds_name, const char* profile) {
  return {name, dds_name, [=](dds::Participant& p, SampleCallback cb) {
            return std::unique_ptr<Subscription>(
                new TypedSubscription<PubSub>(p, dds_name, name, profile, std::move(cb), {}));
          }};
}

const std::vector<TopicEntry>& topics() {
  static const std::vector<TopicEntry> kTopics = {
      entry<msg::StatePubSubType>("state", dds::topics::kState, dds::profiles::kState),
      entry<msg::TrajectoryPubSubType>("trajectory", dds::topics::kTrajectory,
                                       dds::profiles::kTrajectory),
      entry<msg::CommandPubSubType>("command", dds::topics::kCommand, dds::profiles::kCommand),
      entry<msg::StatusPubSubType>("status", dds::topics::kStatus, dds::profiles::kStatus),
      entry<msg::ClockPubSubType>("clock", dds::topics::kClock, dds::profiles::kClock),
      entry<msg::RcLinkHealthPubSubType>("rc_link_health", dds::topics::kRcLinkHealth,
                                         dds::profiles::kRcLinkHealth),
  };
  return kTopics;
}

const TopicEntry& topic_entry(const std::string& name) {
  const std::string short_name = topic_short_name(name);
  for (const TopicEntry& t : topics()) {
    if (short_name == t.name) return t;
  }
  throw std::invalid_argument("no topic '" + name + "'");
}

dds::ParticipantSettings participant_settings(const TopicOptions& o, const std::string& what) {
  dds::ParticipantSettings s;
  s.domain_id = o.domain;
  s.name = "wingswarm_topic_" + what;
  s.profile = o.profile;
  s.security = {o.secure_dir, o.identity.empty() ? "recorder" : o.identity};
  return s;
}

// Runs until stop, the duration, or `done()`; polls at 50 ms (a person's Ctrl-C, not a sync).
void wait(const TopicOptions& o, const std::atomic<bool>& stop, double default_duration,
          const std::function<bool()>& done = {}, const std::function<void(double)>& tick = {}) {
  const double start = steady_now();
  const double duration = o.duration > 0.0 ? o.duration : default_duration;
  while (!stop.load() && (duration <= 0.0 || steady_now() - start < duration)) {
    if (done && done()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (tick) tick(steady_now());
  }
}

std::string csv_header(const Fields& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (i > 0) s += ',';
    s += f[i].name;
  }
  return s;
}
std::string csv_row(const Fields& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (i > 0) s += ',';
    s += f[i].csv;
  }
  return s;
}
std::string text_line(const std::string& topic, const Fields& f) {
  std::string s = topic;
  for (const Field& x : f) s += " " + x.name + "=" + x.text;
  return s;
}

// ---------------------------------------------------------------------------------------------
// list: discovery of every writer and reader on the domain.

class DiscoveryListener : public fdds::DomainParticipantListener {
 public:
  struct Topic {
    std::set<std::string> types;
    std::map<std::string, int> writers;  // participant name -> endpoints
    std::map<std::string, int> readers;
  };
  void on_participant_discovery(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> lock(mutex);
    names[prefix(info.info.m_guid.guidPrefix)] = info.info.m_participantName.to_string();
  }
  void on_publisher_discovery(fdds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
    std::lock_guard<std::mutex> lock(mutex);
    Topic& t = topics[info.info.topicName().to_string()];
    t.types.insert(info.info.typeName().to_string());
    ++t.writers[prefix(info.info.guid().guidPrefix)];
  }
  void on_subscriber_discovery(fdds::DomainParticipant*,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ReaderDiscoveryInfo::DISCOVERED_READER) return;
    std::lock_guard<std::mutex> lock(mutex);
    Topic& t = topics[info.info.topicName().to_string()];
    t.types.insert(info.info.typeName().to_string());
    ++t.readers[prefix(info.info.guid().guidPrefix)];
  }
  static std::string prefix(const eprosima::fastrtps::rtps::GuidPrefix_t& p) {
    std::ostringstream o;
    o << p;
    return o.str();
  }
  std::mutex mutex;
  std::map<std::string, std::string> names;  // guid prefix -> participant name
  std::map<std::string, Topic> topics;
};

std::string participants(const std::map<std::string, int>& by_prefix,
                         const std::map<std::string, std::string>& names) {
  std::string s;
  for (const auto& [prefix, n] : by_prefix) {
    const auto it = names.find(prefix);
    if (!s.empty()) s += ", ";
    s += it == names.end() ? prefix : it->second;
    if (n > 1) s += " x" + std::to_string(n);
  }
  return s.empty() ? "-" : s;
}

// ---------------------------------------------------------------------------------------------
// hz: rate and gaps per topic and key over a window and in total.

struct RateStats {
  std::uint64_t samples = 0;
  double first = 0.0, last = 0.0;                // receipt [s]
  double min_gap = 0.0, max_gap = 0.0;           // between receipts [s]
  double last_stamp = NAN, max_stamp_gap = 0.0;  // between stamps [s]
  void add(double receipt, double stamp) {
    if (samples > 0) {
      const double gap = receipt - last;
      min_gap = samples == 1 ? gap : std::min(min_gap, gap);
      max_gap = std::max(max_gap, gap);
    } else {
      first = receipt;
    }
    if (std::isfinite(last_stamp) && std::isfinite(stamp)) {
      max_stamp_gap = std::max(max_stamp_gap, stamp - last_stamp);
    }
    if (std::isfinite(stamp)) last_stamp = stamp;
    last = receipt;
    ++samples;
  }
  double rate() const {
    return samples > 1 ? static_cast<double>(samples - 1) / (last - first) : 0.0;
  }
};

void print_rate(std::FILE* out, bool csv, const char* label, const std::string& topic,
                std::uint32_t key, const RateStats& r) {
  if (csv) {
    std::fprintf(out, "%s,%s,%u,%llu,%s,%s,%s,%s\n", label, topic.c_str(), key,
                 static_cast<unsigned long long>(r.samples), number(r.rate()).c_str(),
                 number(r.min_gap).c_str(), number(r.max_gap).c_str(),
                 number(r.max_stamp_gap).c_str());
  } else {
    std::fprintf(out,
                 "%s %s id %u: %6.1f Hz, %llu samples, gaps %.1f to %.1f ms, longest stamp gap "
                 "%.1f ms\n",
                 label, topic.c_str(), key, r.rate(), static_cast<unsigned long long>(r.samples),
                 r.min_gap * 1e3, r.max_gap * 1e3, r.max_stamp_gap * 1e3);
  }
}

// ---------------------------------------------------------------------------------------------
// record: raw tables of every topic, and the run folder's tables the analysis reads.

// One plane's valid poses, in arrival order.
struct PoseTrack {
  std::vector<core::MeasuredState> states;
};

// A value of `a` and `b` interpolated at fraction u; angles by their shortest difference.
double lerp(double a, double b, double u) { return a + u * (b - a); }
double lerp_angle(double a, double b, double u) { return a + u * std::remainder(b - a, 2 * M_PI); }

}  // namespace

const std::vector<std::string>& topic_names() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> n;
    for (const TopicEntry& t : topics()) n.emplace_back(t.name);
    return n;
  }();
  return kNames;
}

std::string topic_short_name(const std::string& name) {
  for (const TopicEntry& t : topics()) {
    if (name == t.name || name == t.dds_name) return t.name;
  }
  std::string known;
  for (const TopicEntry& t : topics()) {
    if (!known.empty()) known += ", ";
    known += t.name;
  }
  throw std::invalid_argument("no topic '" + name + "' in the swarm (topics: " + known + ")");
}

int topic_list(const TopicOptions& o, std::FILE* out, const std::atomic<bool>& stop) {
  // The participant is created disabled, so that its listener sees every discovery from the
  // start, then enabled.
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantFactoryQos factory_qos;
  factory->get_qos(factory_qos);
  factory_qos.entity_factory().autoenable_created_entities = false;
  factory->set_qos(factory_qos);
  dds::Participant participant(participant_settings(o, "list"));
  DiscoveryListener listener;
  participant.get()->set_listener(&listener);
  if (participant.get()->enable() != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot enable the DDS participant in domain " +
                             std::to_string(o.domain));
  }
  wait(o, stop, 2.0);
  participant.get()->set_listener(nullptr);
  std::lock_guard<std::mutex> lock(listener.mutex);
  std::fprintf(out, o.csv ? "topic,type,writers,readers\n" : "");
  std::set<std::string> printed;
  auto print = [&](const std::string& name, const char* known) {
    const auto it = listener.topics.find(name);
    std::string type, writers = "-", readers = "-";
    if (it != listener.topics.end()) {
      for (const auto& t : it->second.types) {
        if (!type.empty()) type += '|';
        type += t;
      }
      writers = participants(it->second.writers, listener.names);
      readers = participants(it->second.readers, listener.names);
    }
    if (o.csv) {
      std::fprintf(out, "%s,%s,\"%s\",\"%s\"\n", name.c_str(), type.c_str(), writers.c_str(),
                   readers.c_str());
    } else {
      std::fprintf(out, "%-30s %-16s writers: %s; readers: %s%s\n", name.c_str(),
                   known != nullptr ? known : "(not ours)", writers.c_str(), readers.c_str(),
                   it == listener.topics.end() ? " (nothing on the bus)" : "");
    }
    printed.insert(name);
  };
  // The swarm's topics first (also those nobody writes now), then anything else seen.
  for (const TopicEntry& t : topics()) print(t.dds_name, t.name);
  for (const auto& [name, topic] : listener.topics) {
    if (printed.count(name) == 0) print(name, nullptr);
  }
  return 0;
}

int topic_echo(const std::string& topic, const TopicOptions& o, std::FILE* out,
               const std::atomic<bool>& stop) {
  const TopicEntry& t = topic_entry(topic);
  dds::Participant participant(participant_settings(o, "echo"));
  std::mutex mutex;
  std::uint64_t printed = 0;
  bool header = false;
  auto subscription = t.subscribe(participant, [&](const Sample& s) {
    if (o.id >= 0 && s.key != static_cast<std::uint32_t>(o.id)) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (o.count > 0 && printed >= o.count) return;
    if (o.csv && !header) {
      std::fprintf(out, "%s\n", csv_header(s.fields).c_str());
      header = true;
    }
    std::fprintf(out, "%s\n",
                 o.csv ? csv_row(s.fields).c_str() : text_line(s.topic, s.fields).c_str());
    std::fflush(out);
    ++printed;
  });
  wait(o, stop, 0.0, [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return o.count > 0 && printed >= o.count;
  });
  subscription.reset();
  return 0;
}

int topic_hz(const std::vector<std::string>& names, const TopicOptions& o, std::FILE* out,
             const std::atomic<bool>& stop) {
  if (!(o.window > 0.0)) throw std::invalid_argument("--window must be > 0 s");
  dds::Participant participant(participant_settings(o, "hz"));
  std::mutex mutex;
  std::map<std::pair<std::string, std::uint32_t>, RateStats> window, total;
  std::vector<std::unique_ptr<Subscription>> subscriptions;
  const std::vector<std::string> wanted = names.empty() ? topic_names() : names;
  for (const std::string& name : wanted) {
    subscriptions.push_back(topic_entry(name).subscribe(participant, [&](const Sample& s) {
      if (o.id >= 0 && s.key != static_cast<std::uint32_t>(o.id)) return;
      const double stamp = std::strtod(s.fields.front().csv.c_str(), nullptr);
      std::lock_guard<std::mutex> lock(mutex);
      window[{s.topic, s.key}].add(s.receipt, stamp);
      total[{s.topic, s.key}].add(s.receipt, stamp);
    }));
  }
  if (o.csv) std::fprintf(out, "window,topic,id,samples,rate,min_gap,max_gap,max_stamp_gap\n");
  double next = steady_now() + o.window;
  wait(o, stop, 0.0, {}, [&](double now) {
    if (now < next) return;
    next += o.window;
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [k, r] : window) print_rate(out, o.csv, "window", k.first, k.second, r);
    if (window.empty() && !o.csv) std::fprintf(out, "window: no samples\n");
    window.clear();
    std::fflush(out);
  });
  subscriptions.clear();
  for (const auto& [k, r] : total) print_rate(out, o.csv, "total", k.first, k.second, r);
  std::fflush(out);
  return 0;
}

int topic_record(const TopicOptions& o, std::FILE* out, const std::atomic<bool>& stop) {
  if (o.out_dir.empty()) throw std::invalid_argument("record needs --out DIR");
  if (fs::exists(o.out_dir) && !fs::is_empty(o.out_dir)) {
    throw std::invalid_argument("--out " + o.out_dir + ": exists and is not empty");
  }
  std::string config_text;
  if (!o.config_file.empty()) {
    std::ifstream f(o.config_file);
    if (!f) throw std::invalid_argument("--config " + o.config_file + ": cannot be read");
    std::ostringstream text;
    text << f.rdbuf();
    config_text = text.str();
  }
  agent::RunFolder run(o.out_dir);
  dds::Participant participant(participant_settings(o, "record"));
  std::mutex mutex;
  const double t_begin = steady_now();
  std::map<std::string, std::uint64_t> received;
  std::set<std::string> opened;
  std::map<core::AgentId, PoseTrack> poses;
  std::map<core::AgentId, std::vector<core::ActuatorCommand>> commands;
  std::map<core::AgentId, std::map<std::uint32_t, core::SharedPlan>> plans;
  std::uint64_t malformed = 0;

  // Every sample of every topic as on the bus: TOPIC.csv, with the receipt time.
  auto raw = [&](const Sample& s) {
    std::lock_guard<std::mutex> lock(mutex);
    const std::string name = "bus_" + s.topic;
    if (opened.insert(name).second) {
      std::vector<std::string> columns = {"t_receipt"};
      for (const Field& f : s.fields) columns.push_back(f.name);
      run.open_csv(name, columns);
    }
    run.text_row(name, number(s.receipt - t_begin) + "," + csv_row(s.fields));
    ++received[s.topic];
  };
  std::vector<std::unique_ptr<Subscription>> subscriptions;
  for (const TopicEntry& t : topics()) subscriptions.push_back(t.subscribe(participant, raw));
  // Typed readers for the tables the analysis reads.
  subscriptions.emplace_back(new TypedSubscription<msg::StatePubSubType>(
      participant, dds::topics::kState, "state", dds::profiles::kState, {},
      [&](const msg::State& m) {
        const auto s = dds::from_msg(m);
        std::lock_guard<std::mutex> lock(mutex);
        if (!s) {
          ++malformed;
        } else if (s->quality == core::StateQuality::kValid ||
                   s->quality == core::StateQuality::kFirstFrame) {
          poses[s->agent_id].states.push_back(*s);
        }
      }));
  subscriptions.emplace_back(new TypedSubscription<msg::CommandPubSubType>(
      participant, dds::topics::kCommand, "command", dds::profiles::kCommand, {},
      [&](const msg::Command& m) {
        const auto c = dds::from_msg(m);
        std::lock_guard<std::mutex> lock(mutex);
        if (c)
          commands[c->agent_id].push_back(*c);
        else
          ++malformed;
      }));
  subscriptions.emplace_back(new TypedSubscription<msg::TrajectoryPubSubType>(
      participant, dds::topics::kTrajectory, "trajectory", dds::profiles::kTrajectory, {},
      [&](const msg::Trajectory& m) {
        const core::SharedPlan p = dds::from_msg(m);
        std::lock_guard<std::mutex> lock(mutex);
        plans[p.agent_id].emplace(p.sequence, p);
      }));
  std::fprintf(out, "wingswarm topic record: domain %d%s%s into %s\n", o.domain,
               o.profile.empty() ? "" : ", profile ", o.profile.c_str(), o.out_dir.c_str());
  std::fflush(out);
  double next_flush = steady_now() + 1.0;
  wait(o, stop, 0.0, {}, [&](double now) {
    if (now < next_flush) return;
    next_flush += 1.0;
    std::lock_guard<std::mutex> lock(mutex);
    run.flush();
  });
  subscriptions.clear();  // no callback runs from here on
  const double wall = steady_now() - t_begin;

  // truth.csv and commands.csv: one time grid for every plane (the analysis compares planes
  // sample by sample), at the control rate, over the span every plane was seen in; poses
  // interpolated linearly, commands held.
  constexpr double kGrid = 0.02;
  double from = -INFINITY, to = INFINITY;
  for (auto& [id, track] : poses) {
    auto& v = track.states;
    std::stable_sort(v.begin(), v.end(),
                     [](const auto& a, const auto& b) { return a.stamp < b.stamp; });
    v.erase(std::unique(v.begin(), v.end(),
                        [](const auto& a, const auto& b) { return a.stamp == b.stamp; }),
            v.end());
    if (v.size() < 2) continue;
    from = std::max(from, v.front().stamp);
    to = std::min(to, v.back().stamp);
  }
  for (auto& [id, list] : commands) {
    std::stable_sort(list.begin(), list.end(),
                     [](const auto& a, const auto& b) { return a.stamp < b.stamp; });
  }
  const bool have_grid = std::isfinite(from) && std::isfinite(to) && to > from;
  const double duration = have_grid ? to - from : 0.0;
  // config.yaml: the swarm's scenario file if given; the bus itself carries none.
  if (config_text.empty()) {
    std::ostringstream c;
    c << "# written by wingswarm topic record: the bus carries no scenario file\n"
      << "scenario:\n  name: recorded\n  planes: " << std::max<std::size_t>(1, poses.size())
      << "\n  duration: " << number(duration) << "\n";
    config_text = c.str();
  }
  run.write_file("config.yaml", config_text);
  // The aircraft the scenario file names (else the project's), for the thrust of a throttle.
  const RunConfig recorded_config = read_run_config(o.out_dir);
  const core::AircraftParameters aircraft = core::load_aircraft(
      !recorded_config.aircraft_file.empty() && fs::is_regular_file(recorded_config.aircraft_file)
          ? recorded_config.aircraft_file
          : core::default_aircraft_file());
  std::vector<std::string> truth_columns = {"t", "plane"};
  std::vector<std::string> state_names = {
      "x",      "y",      "z",    "roll", "pitch", "yaw",  "aileron", "elevator",
      "rudder", "thrust", "vx_B", "vy_B", "vz_B",  "wx_B", "wy_B",    "wz_B"};
  truth_columns.insert(truth_columns.end(), state_names.begin(), state_names.end());
  for (const char* c : {"vx_W", "vy_W", "vz_W"}) truth_columns.emplace_back(c);
  run.open_csv("truth", truth_columns);
  run.open_csv("commands", {"t", "plane", "mode", "armed", "aileron", "elevator", "rudder",
                            "throttle", "u_aileron_rate", "u_elevator_rate", "u_rudder_rate",
                            "tracking", "x_d", "y_d", "z_d", "tracking_error"});
  std::size_t grid_rows = 0;
  if (have_grid) {
    const long k0 = std::lround(std::ceil(from / kGrid - 1e-9));
    const long k1 = std::lround(std::floor(to / kGrid + 1e-9));
    for (long k = k0; k <= k1; ++k) {
      const double t = static_cast<double>(k) * kGrid;
      for (const auto& [id, track] : poses) {
        const auto& v = track.states;
        if (v.size() < 2) continue;
        auto hi =
            std::lower_bound(v.begin(), v.end(), t,
                             [](const core::MeasuredState& s, double x) { return s.stamp < x; });
        if (hi == v.begin()) ++hi;
        if (hi == v.end()) --hi;
        const auto& b = *hi;
        const auto& a = *(hi - 1);
        const double u = std::clamp((t - a.stamp) / (b.stamp - a.stamp), 0.0, 1.0);
        core::MeasuredState s = a;
        for (int i = 0; i < 3; ++i) {
          s.p_W(i) = lerp(a.p_W(i), b.p_W(i), u);
          s.v_W(i) = lerp(a.v_W(i), b.v_W(i), u);
          s.w_B(i) = lerp(a.w_B(i), b.w_B(i), u);
          s.euler_zyx(i) = lerp_angle(a.euler_zyx(i), b.euler_zyx(i), u);
        }
        // Deflections are the plane's latest command and thrust the steady thrust of its
        // throttle (neither is measured); 0 before its first command (the analysis needs
        // finite states).
        core::StateVector actuators = core::StateVector::Zero();
        const core::ActuatorCommand* c = nullptr;
        if (const auto it = commands.find(id); it != commands.end()) {
          const auto& list = it->second;
          auto after = std::upper_bound(
              list.begin(), list.end(), t,
              [](double x, const core::ActuatorCommand& y) { return x < y.stamp; });
          if (after != list.begin()) c = &*(after - 1);
        }
        if (c != nullptr) {
          actuators(6) = c->aileron;
          actuators(7) = c->elevator;
          actuators(8) = c->rudder;
          actuators(9) = aircraft.max_thrust() * c->throttle;
        }
        const core::StateVector x = core::to_state_vector(s, actuators);
        std::vector<double> row = {t, static_cast<double>(id)};
        for (int i = 0; i < core::kNx; ++i) row.push_back(x(i));
        for (int i = 0; i < 3; ++i) row.push_back(s.v_W(i));
        run.row("truth", row);
        ++grid_rows;
        if (c != nullptr) {
          const double mode = static_cast<double>(c->mode);
          run.row("commands",
                  {t, static_cast<double>(id), mode, c->armed ? 1.0 : 0.0, c->aileron, c->elevator,
                   c->rudder, c->throttle, NAN, NAN, NAN,
                   c->mode == core::CommandMode::kTracking ? 1.0 : 0.0, NAN, NAN, NAN, NAN});
        }
      }
    }
  }

  // plans.csv and plan_knots.csv: every distinct plan heard, as its wire form carries it.
  run.open_csv("plans", {"t_request", "plane", "t0", "usable", "overrun", "sequence", "tube_radius",
                         "knots"});
  std::vector<std::string> knot_columns = {"plane", "sequence", "t0", "k", "t"};
  knot_columns.insert(knot_columns.end(), state_names.begin(), state_names.end());
  for (const char* c : {"u_aileron_rate", "u_elevator_rate", "u_rudder_rate", "u_throttle"}) {
    knot_columns.emplace_back(c);
  }
  run.open_csv("plan_knots", knot_columns);
  std::uint64_t plans_written = 0, plans_uneven = 0;
  for (const auto& [id, by_sequence] : plans) {
    for (const auto& [sequence, p] : by_sequence) {
      const std::size_t n = p.knots.size();
      run.row("plans", {p.stamp, static_cast<double>(id), p.start, 1.0, 0.0,
                        static_cast<double>(sequence), p.tube_radius, static_cast<double>(n)});
      if (n < 2) continue;
      // The collocation's knots are evenly spaced; the wire's float times are, to float
      // precision. Written as t0 + k h, so that the analysis finds them evenly spaced.
      const double h = (p.knots.back().t - p.knots.front().t) / static_cast<double>(n - 1);
      bool even = h > 0.0;
      for (std::size_t k = 0; k < n && even; ++k) {
        even = std::abs(p.knots[k].t - (p.knots.front().t + h * static_cast<double>(k))) <=
               1e-5 * (1.0 + std::abs(p.knots[k].t));
      }
      if (!even) {
        ++plans_uneven;
        continue;
      }
      for (std::size_t k = 0; k < n; ++k) {
        const core::PlanKnot& q = p.knots[k];
        const Eigen::Vector3d v_B = core::rotation_matrix(q.euler_zyx).transpose() * q.v_W;
        std::vector<double> row = {static_cast<double>(id), static_cast<double>(sequence),
                                   p.start + p.knots.front().t, static_cast<double>(k),
                                   p.start + p.knots.front().t + h * static_cast<double>(k)};
        for (int i = 0; i < 3; ++i) row.push_back(q.p_W(i));
        for (int i = 0; i < 3; ++i) row.push_back(q.euler_zyx(i));
        // Deflections, thrust, body rates and inputs are not on the wire: 0.
        for (int i = 0; i < 4; ++i) row.push_back(0.0);
        for (int i = 0; i < 3; ++i) row.push_back(v_B(i));
        for (int i = 0; i < 3 + 4; ++i) row.push_back(0.0);
        run.row("plan_knots", row);
      }
      ++plans_written;
    }
  }
  run.open_csv("events", {"t", "plane", "other", "event", "value"});

  std::ostringstream summary;
  summary << "recorded_by: wingswarm topic record\ndomain: " << o.domain << "\nprofile: '"
          << o.profile << "'\nwall_time: " << number(wall) << "\nduration: " << number(duration)
          << "\nplanes: " << poses.size() << "\ntruth_rows: " << grid_rows
          << "\nplans: " << plans_written << "\nplans_not_evenly_spaced: " << plans_uneven
          << "\nmalformed: " << malformed << "\nsamples:\n";
  for (const TopicEntry& t : topics())
    summary << "  " << t.name << ": " << received[t.name] << "\n";
  run.write_file("recording.yaml", summary.str());
  run.flush();
  std::fprintf(out, "recorded %.1f s: ", wall);
  for (const TopicEntry& t : topics()) {
    std::fprintf(out, "%s %llu, ", t.name, static_cast<unsigned long long>(received[t.name]));
  }
  std::fprintf(out, "%zu planes, %zu truth rows, %llu plans\n", poses.size(), grid_rows,
               static_cast<unsigned long long>(plans_written));
  return 0;
}

}  // namespace wingswarm::analysis
