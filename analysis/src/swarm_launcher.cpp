#include "swarm_launcher.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "chain_latency.hpp"
#include "child_process.hpp"
#include "netlab.hpp"
#include "wingswarm/agent/agent_log.hpp"
#include "wingswarm/agent/swarm_config.hpp"
#include "wingswarm/core/aircraft.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;
using SteadyClock = std::chrono::steady_clock;

double seconds_since(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

struct Child {
  enum class Kind { kWorld, kAgent, kMocap, kRcGateway, kSteps };
  std::string name;
  std::vector<std::string> argv;
  std::string log;
  double start_after = 0.0;  // [s] after the launch
  pid_t pid = -1;
  bool done = false;
  int exit_code = -1;
  double cpu = 0.0;          // user + system [s]
  bool killed = false;       // by a fault drill
  double stop_seconds = -1;  // from our SIGTERM to its exit [s]; < 0: not stopped by us
  Kind kind = Kind::kAgent;
  bool after_lab_ready = false;  // starts once the world has linked the ptys
};

// Reaps c if it has ended (without waiting), with its exit code and CPU time; true if it has.
bool reap(Child* c) {
  int status = 0;
  rusage usage{};
  if (wait4(c->pid, &status, WNOHANG, &usage) != c->pid) return false;
  c->done = true;
  c->exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  c->cpu = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  return true;
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = line.find(',', start);
    out.push_back(line.substr(start, end - start));
    if (end == std::string::npos) return out;
    start = end + 1;
  }
}

std::string number(double v) {  // as RunFolder writes it
  char buf[32];
  std::snprintf(buf, sizeof buf, std::abs(v) < 1e4 ? "%.9g" : "%.16g", v);
  return buf;
}

// Reads a CSV file's header and rows (empty if it does not exist).
bool read_lines(const fs::path& path, std::string* header, std::vector<std::string>* rows) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  if (!std::getline(f, line)) return false;
  if (header->empty()) *header = line;
  while (std::getline(f, line)) {
    if (!line.empty()) rows->push_back(line);
  }
  return true;
}

// One table of every agent's folder, sorted by the numbers in `key_columns`, written to OUT.
std::vector<std::vector<std::string>> merge_table(const fs::path& out, const std::string& name,
                                                  const std::vector<int>& key_columns,
                                                  std::string* header) {
  std::vector<std::string> rows;
  if (fs::is_directory(out / "agents")) {
    std::vector<fs::path> dirs;
    for (const auto& e : fs::directory_iterator(out / "agents")) dirs.push_back(e.path());
    std::sort(dirs.begin(), dirs.end());
    for (const fs::path& d : dirs) read_lines(d / (name + ".csv"), header, &rows);
  }
  std::vector<std::vector<std::string>> table;
  for (const std::string& r : rows) table.push_back(split_csv_line(r));
  std::stable_sort(table.begin(), table.end(), [&](const auto& a, const auto& b) {
    for (int c : key_columns) {
      const double x = std::stod(a[static_cast<std::size_t>(c)]);
      const double y = std::stod(b[static_cast<std::size_t>(c)]);
      if (x != y) return x < y;
    }
    return false;
  });
  return table;
}

void write_table(const fs::path& path, const std::string& header,
                 const std::vector<std::vector<std::string>>& table) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path.string());
  f << header << '\n';
  for (const auto& row : table) {
    for (std::size_t i = 0; i < row.size(); ++i) f << (i ? "," : "") << row[i];
    f << '\n';
  }
}

double percentile(std::vector<double> v, double p) { return quantile(std::move(v), p); }

// A column of a merged table by its header name.
int column(const std::string& header, const std::string& name) {
  const std::vector<std::string> names = split_csv_line(header);
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::runtime_error("merged table lacks the column " + name);
  return static_cast<int>(it - names.begin());
}

}  // namespace

std::string merge_distributed_run(const std::string& out_dir) {
  const fs::path out(out_dir);
  const agent::SwarmConfig config = agent::load_swarm_config((out / "config.yaml").string());
  // The truth of each plane in time order, to measure the tracking error of each command.
  std::map<int, std::vector<std::pair<double, Eigen::Vector3d>>> truth;
  {
    std::string header;
    std::vector<std::string> rows;
    if (!read_lines(out / "truth.csv", &header, &rows)) {
      throw std::runtime_error(out_dir + ": no truth.csv (did the world run?)");
    }
    for (const std::string& r : rows) {
      const std::vector<std::string> f = split_csv_line(r);
      truth[std::stoi(f[1])].push_back(
          {std::stod(f[0]), Eigen::Vector3d(std::stod(f[2]), std::stod(f[3]), std::stod(f[4]))});
    }
  }
  const auto truth_at = [&](int plane, double t, Eigen::Vector3d* p) {
    const auto& v = truth[plane];
    const auto it = std::lower_bound(v.begin(), v.end(), t,
                                     [](const auto& e, double x) { return e.first < x; });
    if (it == v.end() || (it == v.begin() && it->first > t + 1e-9)) return false;
    if (std::abs(it->first - t) < 1e-9 || it == v.begin()) {
      *p = it->second;
      return true;
    }
    const auto& a = *(it - 1);
    const double w = (t - a.first) / (it->first - a.first);
    *p = a.second + w * (it->second - a.second);
    return true;
  };

  std::string header;
  auto estimates = merge_table(out, "estimates", {0, 1}, &header);
  write_table(out / "estimates.csv", header, estimates);
  header.clear();
  auto commands = merge_table(out, "commands", {0, 1}, &header);
  std::uint64_t tracked = 0, within = 0, failsafe = 0;
  double err_sum = 0.0, err_max = 0.0;
  // The flight is the truth's span: agents outlive the world by a moment at the end.
  double t_end = -1e300;
  for (const auto& [plane, v] : truth) {
    if (!v.empty()) t_end = std::max(t_end, v.back().first);
  }
  if (!header.empty()) {
    const int mode = column(header, "mode");
    for (const auto& row : commands) {
      if (std::stod(row[0]) <= t_end && std::stod(row[static_cast<std::size_t>(mode)]) == 3.0) {
        ++failsafe;  // CommandMode::kFailsafe
      }
    }
    const int tracking = column(header, "tracking"), xd = column(header, "x_d");
    const int err_col = column(header, "tracking_error");
    for (auto& row : commands) {
      if (std::stod(row[static_cast<std::size_t>(tracking)]) == 0.0) continue;
      Eigen::Vector3d p;
      if (!truth_at(std::stoi(row[1]), std::stod(row[0]), &p)) continue;
      const Eigen::Vector3d d(std::stod(row[static_cast<std::size_t>(xd)]),
                              std::stod(row[static_cast<std::size_t>(xd) + 1]),
                              std::stod(row[static_cast<std::size_t>(xd) + 2]));
      const double e = (p - d).norm();
      row[static_cast<std::size_t>(err_col)] = number(e);
      ++tracked;
      if (e < config.tracking_threshold) ++within;
      err_sum += e;
      err_max = std::max(err_max, e);
    }
  }
  write_table(out / "commands.csv", header, commands);
  header.clear();
  auto plans = merge_table(out, "plans", {0, 1}, &header);
  std::vector<double> solve_times;
  if (!header.empty()) {
    const int wall = column(header, "solve_wall_time");
    for (const auto& row : plans) solve_times.push_back(std::stod(row[static_cast<std::size_t>(wall)]));
  }
  write_table(out / "plans.csv", header, plans);
  header.clear();
  write_table(out / "plan_knots.csv", header, merge_table(out, "plan_knots", {2, 0, 3}, &header));
  // Events: the world's and the agents'. The world's own are kept in world_events.csv, so that
  // merging again gives the same file.
  {
    if (!fs::exists(out / "world_events.csv") && fs::exists(out / "events.csv")) {
      fs::copy_file(out / "events.csv", out / "world_events.csv");
    }
    std::string h;
    std::vector<std::string> rows;
    read_lines(out / "world_events.csv", &h, &rows);
    std::vector<std::vector<std::string>> table;
    for (const std::string& r : rows) table.push_back(split_csv_line(r));
    for (auto& row : merge_table(out, "events", {0, 1}, &h)) table.push_back(std::move(row));
    std::stable_sort(table.begin(), table.end(), [](const auto& a, const auto& b) {
      return std::stod(a[0]) < std::stod(b[0]);
    });
    if (h.empty()) h = "t,plane,other,event,value";
    write_table(out / "events.csv", h, table);
  }
  // What each agent measured of its peers' plans, over the flight.
  std::vector<double> plan_ages;
  {
    header.clear();
    const auto links = merge_table(out, "peer_links", {0, 1, 2}, &header);
    write_table(out / "peer_links.csv", header, links);
    if (!header.empty()) {
      const int age = column(header, "plan_age");
      for (const auto& row : links) {
        if (std::stod(row[0]) <= t_end) plan_ages.push_back(std::stod(row[static_cast<std::size_t>(age)]));
      }
    }
  }
  // Plan latency, publish to receipt (real time only).
  std::vector<double> latency;
  {
    std::string h;
    std::vector<std::string> rows;
    read_lines(out / "plan_latency.csv", &h, &rows);
    for (const std::string& r : rows) latency.push_back(std::stod(split_csv_line(r)[3]));
  }
  // Per agent: its summary, and the share of its peers' plans it received.
  const int n = config.scenario.planes;
  std::vector<core::ConfigNode> agents;
  std::uint64_t late = 0, published_total = 0, solves = 0, deadline_stops = 0;
  // Each agent's measure of each peer: the link's loss of samples, the plans of which no copy came.
  double peer_loss_min = 1.0, peer_loss_max = 0.0, plan_loss_max = 0.0;
  std::vector<double> published(static_cast<std::size_t>(n), 0.0), received(published);
  std::vector<bool> reported(static_cast<std::size_t>(n), false);  // left a summary
  for (int i = 1; i <= n; ++i) {
    const fs::path s = out / "agents" / std::to_string(i) / "summary.yaml";
    if (!fs::is_regular_file(s)) continue;
    const core::ConfigNode a = core::ConfigNode::load_file(s.string());
    late += static_cast<std::uint64_t>(a.number_or("plans_late", 0.0));
    solves += static_cast<std::uint64_t>(a.number_or("solves", 0.0));
    deadline_stops += static_cast<std::uint64_t>(a.number_or("deadline_stops", 0.0));
    reported[static_cast<std::size_t>(i - 1)] = true;
    published[static_cast<std::size_t>(i - 1)] = a.number_or("plans_published", 0.0);
    received[static_cast<std::size_t>(i - 1)] = a.number_or("plans_received", 0.0);
    published_total += static_cast<std::uint64_t>(published[static_cast<std::size_t>(i - 1)]);
    if (a.has("peers")) {
      for (const std::string& peer : a["peers"].keys()) {
        const double loss = a["peers"][peer].number_or("loss", 0.0);
        peer_loss_min = std::min(peer_loss_min, loss);
        peer_loss_max = std::max(peer_loss_max, loss);
        plan_loss_max = std::max(plan_loss_max, a["peers"][peer].number_or("plan_loss", 0.0));
      }
    }
  }
  if (peer_loss_min > peer_loss_max) peer_loss_min = peer_loss_max = 0.0;
  // Fallbacks after activation: a plane flies its fallback from activation to its first plan.
  std::uint64_t fallbacks = 0;
  {
    std::string h;
    std::vector<std::string> rows;
    read_lines(out / "events.csv", &h, &rows);
    std::map<std::string, std::string> activated_at;  // plane -> the activation's t, as written
    for (const std::string& r : rows) {
      const std::vector<std::string> f = split_csv_line(r);
      if (f.size() < 4) continue;
      const int code = std::stoi(f[3]);
      if (code == static_cast<int>(agent::Event::kActivation)) activated_at[f[1]] = f[0];
      if (code == static_cast<int>(agent::Event::kFallback) && activated_at[f[1]] != f[0]) ++fallbacks;
    }
  }
  // The network lab's counters (network.yaml), summed over hosts.
  std::map<std::string, double> net;  // counter name -> packets, over hosts
  const bool lab = fs::is_regular_file(out / "network.yaml");
  if (lab) {
    const core::ConfigNode file = core::ConfigNode::load_file((out / "network.yaml").string());
    if (file.has("counters")) {
      for (const std::string& host : file["counters"].keys()) {
        const core::ConfigNode c = file["counters"][host];
        for (const std::string& name : c.keys()) net[name] += c.number(name);
      }
    }
  }
  double worst_share = 1.0;
  for (int i = 0; i < n; ++i) {
    if (!reported[static_cast<std::size_t>(i)]) continue;  // a killed agent
    double expected = 0.0;
    for (int j = 0; j < n; ++j) expected += j == i ? 0.0 : published[static_cast<std::size_t>(j)];
    if (expected > 0.0) worst_share = std::min(worst_share, received[static_cast<std::size_t>(i)] / expected);
  }
  const core::ConfigNode world = core::ConfigNode::load_file((out / "world_summary.yaml").string());
  const double duration = world.number_or("duration", 0.0);
  const double wall = world.number_or("wall_time", 0.0);

  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line, "%s, %d plane(s), %.1f s, seed %llu, %s clock (distributed)\n",
                config.scenario.name.c_str(), n, duration,
                static_cast<unsigned long long>(config.seed), world.string_or("clock", "?").c_str());
  o << line;
  std::snprintf(line, sizeof line,
                "  collisions %.0f (airframe parts), minimum distance %.3f m, average closest pair "
                "%.3f m, closest part gap %.3f m\n",
                world.number_or("collisions", 0.0), world.number_or("min_distance", -1.0),
                world.number_or("mean_closest_pair", 0.0), world.number_or("min_part_distance", -1.0));
  o << line;
  std::snprintf(line, sizeof line,
                "  tracking errors under rho = %.2f m: %.1f %% of %llu (mean %.3f m, max %.3f m)\n",
                config.tracking_threshold, tracked ? 100.0 * within / tracked : 0.0,
                static_cast<unsigned long long>(tracked), tracked ? err_sum / tracked : 0.0, err_max);
  o << line;
  std::snprintf(line, sizeof line,
                "  solve time ms: median %.1f, p95 %.1f, p99 %.1f, max %.1f over %zu intervals; "
                "deadline misses %llu; failsafe cycles in flight %llu\n",
                1e3 * percentile(solve_times, 0.5), 1e3 * percentile(solve_times, 0.95),
                1e3 * percentile(solve_times, 0.99), 1e3 * percentile(solve_times, 1.0),
                solve_times.size(), static_cast<unsigned long long>(late),
                static_cast<unsigned long long>(failsafe));
  o << line;
  std::snprintf(line, sizeof line,
                "  intervals planned in time %.2f %% of %llu (no answer at the switch: %llu; "
                "attempts stopped at the deadline: %llu)\n",
                solves ? 100.0 * (1.0 - static_cast<double>(late) / static_cast<double>(solves)) : 0.0,
                static_cast<unsigned long long>(solves), static_cast<unsigned long long>(late),
                static_cast<unsigned long long>(deadline_stops));
  o << line;
  std::snprintf(line, sizeof line,
                "  plans published %llu; the least any agent received of its peers' %.1f %%\n",
                static_cast<unsigned long long>(published_total), 100.0 * worst_share);
  o << line;
  if (!latency.empty()) {
    std::snprintf(line, sizeof line,
                  "  plan latency, publish to receipt, ms: median %.3f, p99 %.3f (%zu receipts)\n",
                  1e3 * percentile(latency, 0.5), 1e3 * percentile(latency, 0.99), latency.size());
    o << line;
  }
  std::snprintf(line, sizeof line,
                "  peers' plan age ms: median %.0f, max %.0f; fallbacks %llu\n",
                1e3 * percentile(plan_ages, 0.5), 1e3 * percentile(plan_ages, 1.0),
                static_cast<unsigned long long>(fallbacks));
  o << line;
  const double net_seen = net["plan_in_seen"], net_dropped = net["plan_in_dropped"];
  const double state_seen = net["state_in_seen"], state_dropped = net["state_in_dropped"];
  if (lab || config.network.any_loss()) {
    std::snprintf(line, sizeof line,
                  "  network: injected loss plan %.0f %% (%s), state %.0f %%, command %.0f %%; "
                  "plan datagrams dropped %.1f %% of %.0f, state %.1f %% of %.0f; agents' "
                  "measured loss of peers' plan samples %.1f-%.1f %%, plans with no copy "
                  "received at most %.1f %%\n",
                  100.0 * config.network.loss_plan, config.network.loss_direction.c_str(),
                  100.0 * config.network.loss_state, 100.0 * config.network.loss_command,
                  net_seen > 0.0 ? 100.0 * net_dropped / net_seen : 0.0, net_seen,
                  state_seen > 0.0 ? 100.0 * state_dropped / state_seen : 0.0, state_seen,
                  100.0 * peer_loss_min, 100.0 * peer_loss_max, 100.0 * plan_loss_max);
    o << line;
  }
  // A lab flight: the chain's latency, pose true to the command it caused at the relay.
  ChainLatency chain;
  // (Without agents, e.g. the surface steps, there is no command to trace.)
  const bool lab_run = fs::is_regular_file(out / "relay.csv") && !estimates.empty();
  if (lab_run) {
    chain = measure_chain_latency(out.string());
    std::snprintf(line, sizeof line,
                  "  chain latency, pose true to its command at the relay, ms: median %.1f, p99 "
                  "%.1f, max %.1f (%zu commands traced of %zu that changed the pulses)\n",
                  1e3 * chain.median, 1e3 * chain.p99, 1e3 * chain.max, chain.samples.size(),
                  chain.changes);
    o << line;
  }
  std::snprintf(line, sizeof line, "  wall time %.1f s, real-time factor %.2f\n", wall,
                wall > 0.0 ? duration / wall : 0.0);
  o << line;

  std::ostringstream y;
  y.precision(8);
  y << "scenario: " << config.scenario.name << "\nplanes: " << n << "\nseed: " << config.seed
    << "\nclock: " << world.string_or("clock", "?") << "\nduration: " << duration
    << "\nwall_time: " << wall << "\ncollisions: " << world.number_or("collisions", 0.0)
    << "\nmin_distance: " << world.number_or("min_distance", -1.0)
    << "\nmean_closest_pair: " << world.number_or("mean_closest_pair", 0.0)
    << "\ntracking_fraction: " << (tracked ? static_cast<double>(within) / tracked : 0.0)
    << "\nsolve_time_median: " << percentile(solve_times, 0.5)
    << "\nsolve_time_p99: " << percentile(solve_times, 0.99) << "\ndeadline_misses: " << late
    << "\nfailsafe_cycles: " << failsafe << "\nsolves: " << solves
    << "\ndeadline_stops: " << deadline_stops << "\nplans_published: " << published_total
    << "\nleast_plan_share: " << worst_share
    << "\nplan_latency_median: " << (latency.empty() ? -1.0 : percentile(latency, 0.5))
    << "\nplan_latency_p99: " << (latency.empty() ? -1.0 : percentile(latency, 0.99))
    << "\nplan_age_median: " << (plan_ages.empty() ? -1.0 : percentile(plan_ages, 0.5))
    << "\nplan_age_max: " << (plan_ages.empty() ? -1.0 : percentile(plan_ages, 1.0))
    << "\nfallbacks: " << fallbacks << "\npeer_plan_loss_min: " << peer_loss_min
    << "\npeer_plan_loss_max: " << peer_loss_max << "\npeer_plans_missed_max: " << plan_loss_max
    << "\nnetwork_plan_datagrams: " << net_seen
    << "\nnetwork_plan_dropped: " << (net_seen > 0.0 ? net_dropped / net_seen : 0.0)
    << "\nnetwork_state_datagrams: " << state_seen
    << "\nnetwork_state_dropped: " << (state_seen > 0.0 ? state_dropped / state_seen : 0.0) << "\n";
  if (lab_run) {
    y << "chain_latency_median: " << chain.median << "\nchain_latency_p99: " << chain.p99
      << "\nchain_latency_max: " << chain.max << "\nchain_latency_samples: " << chain.samples.size()
      << "\nchain_latency_candidates: " << chain.changes
      << "\nchain_latency_unmatched: " << chain.unmatched << "\n";
  }
  std::ofstream(out / "summary.yaml") << y.str();
  return o.str();
}

namespace {
agent::SwarmConfig scenario_config(const std::string& config_file,
                                   const std::vector<std::string>& sets) {
  agent::SwarmConfig config = config_file.empty()
                                  ? agent::SwarmConfig::defaults(core::default_aircraft_file())
                                  : agent::load_swarm_config(config_file);
  for (const std::string& s : sets) agent::set_field(&config, s);
  config.validate();
  return config;
}
}  // namespace

std::string scenario_file_text(const std::string& config_file, const std::vector<std::string>& sets) {
  return agent::to_yaml(scenario_config(config_file, sets));
}

std::string default_lab_dir() { return WINGSWARM_LAB_SIM_DIR; }

FlySummary fly_distributed(const FlyOptions& options, const std::atomic<bool>& stop) {
  agent::SwarmConfig config = scenario_config(options.config_file, options.sets);
  if (options.io != "dds" && options.io != "lab") {
    throw std::invalid_argument("--io must be dds or lab, not " + options.io);
  }
  const bool lab_io = options.io == "lab";
  if (lab_io && (options.clock != "real" || options.hosts != "local" ||
                 !options.secure_dir.empty())) {
    throw std::invalid_argument("--io lab flies in real time on this host, without --secure (the "
                                "gateways' own DDS settings): not with --clock lockstep, --hosts "
                                "netns or --secure");
  }
  if (options.surface_steps && (!lab_io || config.scenario.planes != 1)) {
    throw std::invalid_argument("the surface steps fly one plane through the lab: --io lab "
                                "--planes 1");
  }
  const fs::path lab_dir = options.lab_dir.empty() ? fs::path(default_lab_dir())
                                                   : fs::absolute(options.lab_dir);
  if (lab_io) {
    std::vector<std::string> files = {"lab.yaml", "mocap.yaml"};
    for (int i = 1; i <= config.scenario.planes; ++i) {
      files.push_back("rc_gateway_" + std::to_string(i) + ".yaml");
    }
    for (const std::string& f : files) {
      if (!fs::is_regular_file(lab_dir / f)) {
        throw std::invalid_argument("--lab " + lab_dir.string() + ": no " + f + " (a lab folder "
                                    "holds lab.yaml, mocap.yaml and rc_gateway_N.yaml for each of "
                                    "the " + std::to_string(config.scenario.planes) + " planes)");
      }
    }
  }
  if (options.clock != "real" && options.clock != "lockstep") {
    throw std::invalid_argument("--clock must be real or lockstep, not " + options.clock);
  }
  if (options.hosts != "local" && options.hosts != "netns") {
    throw std::invalid_argument("--hosts must be local or netns, not " + options.hosts);
  }
  const bool in_lab = options.hosts == "netns";
  if (!in_lab && (config.network.any_loss() || config.network.cut_agent > 0)) {
    throw std::invalid_argument("network.loss_* and network.cut_agent need a network to act on: "
                                "fly with --hosts netns");
  }
  // The lab's gateways use Fast DDS's builtin transports (their config files' dds: sections): the
  // agents and the world use the same.
  const std::string profile = !options.profile.empty() ? options.profile
                              : in_lab                 ? "wingswarm.udp"
                              : lab_io                 ? "wingswarm.default"
                                                       : "wingswarm.loopback";
  if (in_lab && profile == "wingswarm.loopback") {
    throw std::invalid_argument("the loopback profile cannot reach other hosts: use wingswarm.udp "
                                "with --hosts netns");
  }
  const fs::path out(options.out_dir);
  if (fs::exists(out) && !fs::is_empty(out)) {
    throw std::invalid_argument("run folder " + options.out_dir + " exists and is not empty");
  }
  fs::create_directories(out / "agents");
  const std::string config_path = (out / "config.yaml").string();
  std::ofstream(config_path) << agent::to_yaml(config);

  const fs::path build = fs::path(own_executable()).parent_path().parent_path();
  const std::string agent_exe =
      options.agent_exe.empty() ? (build / "agent" / "wingswarm-agent").string() : options.agent_exe;
  const std::string world_exe = options.world_exe.empty()
                                    ? (build / "sim_world" / "wingswarm-world").string()
                                    : options.world_exe;
  const std::string mocap_exe = options.mocap_exe.empty()
                                    ? (build / "mocap_gateway" / "wingswarm-mocap").string()
                                    : options.mocap_exe;
  const std::string rc_exe = options.rc_gateway_exe.empty()
                                 ? (build / "rc_gateway" / "rc_gateway").string()
                                 : options.rc_gateway_exe;
  const std::string tool_exe = options.tool_exe.empty() ? own_executable() : options.tool_exe;
  std::vector<std::string> exes = {agent_exe, world_exe};
  if (lab_io) {
    exes.push_back(mocap_exe);
    exes.push_back(rc_exe);
  }
  for (const std::string& exe : exes) {
    if (access(exe.c_str(), X_OK) != 0) throw std::runtime_error("cannot run " + exe);
  }
  // Swarm time is the system clock less the epoch. The lab's gateways stamp with the system
  // clock itself, as in a real lab: there the epoch is 0.
  const double epoch = lab_io ? 0.0
                              : std::floor(std::chrono::duration<double>(
                                    std::chrono::system_clock::now().time_since_epoch()).count());
  std::vector<std::string> common = {"--config", config_path, "--domain",
                                     std::to_string(options.domain), "--profile", profile,
                                     "--clock", options.clock};
  // The network lab: made before any process starts, removed when the flight is over (also on an
  // exception); its rules are in place before the first datagram.
  std::unique_ptr<NetLab> lab;
  if (in_lab) {
    lab = std::make_unique<NetLab>(config.scenario.planes, options.multicast);
    const HostAddresses addresses = lab->addresses(options.domain);
    for (int h = 0; h < lab->hosts(); ++h) {
      lab->apply(h, host_ruleset(config.network, addresses, h, !options.multicast));
    }
  }
  // Without multicast, every process is told the other hosts' addresses.
  const auto host_args = [&](int host, std::vector<std::string> argv) {
    if (!lab) return argv;
    if (!options.multicast) {
      std::string peers;
      for (int h = 0; h < lab->hosts(); ++h) {
        if (h != host) peers += (peers.empty() ? "" : ",") + lab->address(h);
      }
      argv.push_back("--peers");
      argv.push_back(peers);
    }
    return lab->inside(host, argv);
  };
  if (!options.secure_dir.empty()) {
    common.push_back("--secure");
    common.push_back(fs::absolute(options.secure_dir).string());
  }
  if (options.clock == "real") {
    common.push_back("--epoch");
    common.push_back(std::to_string(static_cast<long long>(epoch)));
  }
  std::vector<Child> children;
  Child world{"world", {world_exe}, (out / "world.log").string(), options.world_delay};
  world.kind = Child::Kind::kWorld;
  for (const auto& a : common) world.argv.push_back(a);
  world.argv.push_back("--out");
  world.argv.push_back(out.string());
  if (lab_io) {
    for (const std::string& a : {std::string("--io"), std::string("lab"), std::string("--lab"),
                                 (lab_dir / "lab.yaml").string()}) {
      world.argv.push_back(a);
    }
    if (options.surface_steps) {
      // No agent: fly at once, and the throw lasts until the steps' commands have armed the link.
      for (const char* a : {"--no-wait", "--launch-hold", "6"}) world.argv.push_back(a);
    }
  }
  for (const auto& a : options.world_args) world.argv.push_back(a);
  world.argv = host_args(0, world.argv);
  children.push_back(world);
  if (lab_io) {
    Child mocap{"mocap", {mocap_exe, "--config", (lab_dir / "mocap.yaml").string(), "--domain",
                          std::to_string(options.domain), "--stats-interval", "5"},
                (out / "mocap.log").string()};
    mocap.kind = Child::Kind::kMocap;
    children.push_back(mocap);
    for (int i = 1; i <= config.scenario.planes; ++i) {
      const std::string n = std::to_string(i);
      Child rc{"rc_gateway " + n,
               {rc_exe, "--config", (lab_dir / ("rc_gateway_" + n + ".yaml")).string(), "--port",
                (out / "ptys" / ("plane" + n)).string(), "--domain",
                std::to_string(options.domain), "--stats-interval", "5"},
               (out / ("rc_gateway_" + n + ".log")).string()};
      rc.kind = Child::Kind::kRcGateway;
      rc.after_lab_ready = true;
      children.push_back(rc);
    }
  }
  if (options.surface_steps) {
    Child steps{"steps", {tool_exe, "steps", "--id", "1", "--domain",
                          std::to_string(options.domain), "--profile", profile, "--epoch",
                          std::to_string(static_cast<long long>(epoch)), "--config", config_path,
                          "--out", (out / "steps.csv").string()},
                (out / "steps.log").string()};
    for (const auto& a : options.steps_args) steps.argv.push_back(a);
    steps.kind = Child::Kind::kSteps;
    steps.after_lab_ready = true;
    children.push_back(steps);
  }
  for (int i = 1; i <= config.scenario.planes && !options.surface_steps; ++i) {
    const fs::path dir = out / "agents" / std::to_string(i);
    fs::create_directories(dir);
    Child a{"agent " + std::to_string(i), {agent_exe, "--id", std::to_string(i)},
            (dir / "agent.log").string(),
            static_cast<std::size_t>(i - 1) < options.agent_delays.size()
                ? options.agent_delays[static_cast<std::size_t>(i - 1)]
                : 0.0};
    for (const auto& arg : common) a.argv.push_back(arg);
    if (options.command_latency >= 0.0) {
      a.argv.push_back("--command-latency");
      a.argv.push_back(number(options.command_latency));
    }
    a.argv.push_back("--out");
    a.argv.push_back(dir.string());
    a.argv = host_args(i, a.argv);
    children.push_back(a);
  }

  // The live view (--view): a read-only participant beside the flight, started first so that it
  // sees the swarm from discovery on. It neither keeps the flight alive nor ends it.
  Child view{"view", {}, (out / "view.log").string()};
  if (options.view_port >= 0) {
    if (lab) {
      throw std::invalid_argument("--view shows a flight on this host's network: not with "
                                  "--hosts netns");
    }
    const std::string view_exe = options.view_exe.empty()
                                     ? (build / "viewer" / "wingswarm-view").string()
                                     : options.view_exe;
    if (access(view_exe.c_str(), X_OK) != 0) throw std::runtime_error("cannot run " + view_exe);
    view.argv = {view_exe, "--domain", std::to_string(options.domain), "--profile", profile,
                 "--config", config_path, "--port", std::to_string(options.view_port)};
    // A secure swarm is seen with the read-only identity that swarm_pki.sh makes for tools.
    if (!options.secure_dir.empty()) {
      view.argv.push_back("--secure");
      view.argv.push_back(fs::absolute(options.secure_dir).string());
    }
    view.pid = spawn_process(view.argv, view.log);
  }
  // Should the flight end by an exception, the view does not outlive it.
  struct ViewGuard {
    Child* c;
    ~ViewGuard() {
      if (c->pid > 0 && !c->done) {
        kill(c->pid, SIGKILL);
        waitpid(c->pid, nullptr, 0);
      }
    }
  } view_guard{&view};
  if (view.pid > 0) {
    if (options.progress) {
      std::printf("wingswarm fly: live view on http://127.0.0.1:%d/ (log %s)\n",
                  options.view_port, view.log.c_str());
      std::fflush(stdout);
    }
  }

  const auto t0 = SteadyClock::now();
  bool stopping = false;
  bool lab_ready = false;  // the world said its ptys are linked
  bool world_flew = false;  // the world said its flight is over (the lab then stops the rest)
  double stop_sent = -1.0;
  double flying_at = -1.0;               // when the world said it flies [s after the launch]
  double cut_down = -1.0, cut_up = -1.0;  // swarm times of the link cut
  std::size_t log_read = 0;
  std::string progress, shown;
  const bool tty = isatty(STDOUT_FILENO) != 0;
  const auto alive = [&] {
    return std::any_of(children.begin(), children.end(),
                       [](const Child& c) { return c.pid > 0 && !c.done; });
  };
  const auto pending = [&] {
    return std::any_of(children.begin(), children.end(),
                       [&](const Child& c) { return c.pid < 0 && !children.front().done; });
  };
  while (alive() || (!stopping && pending())) {
    const double now = seconds_since(t0);
    for (Child& c : children) {
      if (!stopping && c.pid < 0 && now >= c.start_after && (lab_ready || !c.after_lab_ready)) {
        c.pid = spawn_process(c.argv, c.log);
      }
    }
    for (const auto& [id, at] : options.kill_agents) {
      const auto it = std::find_if(children.begin(), children.end(), [id = id](const Child& x) {
        return x.kind == Child::Kind::kAgent && x.name == "agent " + std::to_string(id);
      });
      if (it == children.end()) continue;
      Child& c = *it;
      if (c.pid > 0 && !c.done && now >= at && !c.killed) {
        kill(c.pid, SIGKILL);
        c.killed = true;
      }
    }
    // Reap whatever ended, with its CPU time.
    for (Child& c : children) {
      if (c.pid <= 0 || c.done) continue;
      if (reap(&c)) {
        if (stopping) c.stop_seconds = now - stop_sent;
        if (&c != &children.front() && !stopping && (c.exit_code != 0 || options.clock == "real")) {
          std::fprintf(stderr, "\nwingswarm fly: %s ended (exit %d) while the world flies\n",
                       c.name.c_str(), c.exit_code);
        }
      }
    }
    // The view failing (its port taken, say) is said at once; the flight goes on without it.
    if (view.pid > 0 && !view.done && reap(&view)) {
      std::fprintf(stderr, "\nwingswarm fly: the live view ended (exit %d): see %s\n",
                   view.exit_code, view.log.c_str());
    }
    if (!stopping && (stop.load() || children.front().done || (lab_io && world_flew))) {
      stopping = true;
      stop_sent = now;
      for (Child& c : children) {
        if (c.pid > 0 && !c.done) kill(c.pid, SIGTERM);
      }
    }
    if (stopping && now - stop_sent > options.stop_timeout) {
      for (Child& c : children) {
        if (c.pid > 0 && !c.done) kill(c.pid, SIGKILL);
      }
    }
    {
      std::ifstream log(children.front().log);
      log.seekg(static_cast<std::streamoff>(log_read));
      for (std::string l; std::getline(log, l);) {
        log_read += l.size() + 1;
        const auto at = l.find("t = ");
        if (at != std::string::npos) progress = l.substr(at);
        if (flying_at < 0.0 && l.find("flying") != std::string::npos) flying_at = now;
        if (l.find("wingswarm-world: lab:") != std::string::npos) lab_ready = true;
        if (l.find("wingswarm-world: flew") != std::string::npos) world_flew = true;
      }
    }
    if (lab && config.network.cut_agent > 0 && flying_at >= 0.0 && !stopping) {
      const double swarm_now = std::chrono::duration<double>(
          std::chrono::system_clock::now().time_since_epoch()).count() - epoch;
      if (cut_down < 0.0 && now >= flying_at + config.network.cut_start) {
        lab->set_link(config.network.cut_agent, false);
        cut_down = swarm_now;
      } else if (cut_down >= 0.0 && cut_up < 0.0 &&
                 now >= flying_at + config.network.cut_start + config.network.cut_seconds) {
        lab->set_link(config.network.cut_agent, true);
        cut_up = swarm_now;
      }
    }
    if (options.progress) {
      if (!progress.empty() && progress != shown) {
        std::printf(tty ? "\rwingswarm fly: %s   " : "wingswarm fly: %s\n", progress.c_str());
        std::fflush(stdout);
        shown = progress;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (options.progress && tty) std::printf("\n");
  if (view.pid > 0 && !view.done) {
    kill(view.pid, SIGTERM);
    const auto stop_view = SteadyClock::now();
    bool killed = false;
    while (!reap(&view)) {
      if (!killed && seconds_since(stop_view) > options.stop_timeout) {
        kill(view.pid, SIGKILL);
        killed = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    view.stop_seconds = seconds_since(stop_view);
  }

  FlySummary summary;
  summary.world_exit = children.front().exit_code;
  std::ostringstream cpu;
  cpu << "  CPU per process [s]: world " << number(children.front().cpu);
  bool first_agent = true;
  for (std::size_t i = 1; i < children.size(); ++i) {
    if (children[i].kind != Child::Kind::kAgent) continue;
    summary.agent_exits.push_back(children[i].exit_code);
    cpu << (first_agent ? "; agents " : ", ") << number(children[i].cpu);
    first_agent = false;
  }
  for (std::size_t i = 1; i < children.size(); ++i) {
    if (children[i].kind == Child::Kind::kAgent) continue;
    cpu << "; " << children[i].name << " " << number(children[i].cpu);
    if (children[i].kind == Child::Kind::kRcGateway) {
      summary.gateway_exits.push_back(children[i].exit_code);
    }
  }
  if (view.pid > 0) cpu << "; view " << number(view.cpu);
  cpu << "\n";
  {
    std::ofstream f(out / "processes.yaml");
    const auto entry = [&f](const std::string& name, const Child& c) {
      f << name << ": {exit: " << c.exit_code << ", cpu: " << c.cpu
        << ", stop_seconds: " << c.stop_seconds << "}\n";
    };
    for (const Child& c : children) {
      std::string name = c.name;
      std::replace(name.begin(), name.end(), ' ', '_');
      entry(name, c);
    }
    if (view.pid > 0) entry("viewer", view);
  }
  if (lab) {
    std::ofstream f(out / "network.yaml");
    f << "hosts: netns\ndiscovery: " << (options.multicast ? "multicast" : "initial_peers")
      << "\nprofile: " << profile << "\naddresses: {world: " << lab->address(0);
    for (int h = 1; h < lab->hosts(); ++h) f << ", " << h << ": " << lab->address(h);
    f << "}\n";
    if (config.network.cut_agent > 0) {
      f << "cut: {agent: " << config.network.cut_agent << ", down: " << number(cut_down)
        << ", up: " << number(cut_up) << "}\n";
    }
    f << "counters:\n";
    for (int h = 0; h < lab->hosts(); ++h) {
      const auto counters = lab->counters(h);
      f << "  " << (h == 0 ? std::string("world") : std::to_string(h)) << ": {";
      bool first = true;
      for (const auto& [name, packets] : counters) {
        f << (first ? "" : ", ") << name << ": " << packets;
        first = false;
      }
      f << "}\n";
    }
    f.close();
    lab.reset();
  }
  if (fs::is_regular_file(out / "world_summary.yaml")) {
    summary.text = merge_distributed_run(out.string()) + cpu.str();
  } else {
    summary.text = "the world wrote no summary (exit " + std::to_string(summary.world_exit) +
                   "): see " + children.front().log + "\n";
  }
  return summary;
}

}  // namespace wingswarm::analysis
