#include "chain_latency.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>

#include "csv_table.hpp"
#include "wingswarm/core/yaml_config.hpp"
#include "wingswarm/rc/channel_map.hpp"
#include "wingswarm/rc/gateway_settings.hpp"

namespace wingswarm::analysis {
namespace {

namespace fs = std::filesystem;

using Pulses = std::array<double, 8>;

constexpr double kSameStamp =
    2e-6;  // both files write a stamp alike (to 1 us on the system clock) [s]
constexpr double kMaxCommandToRelay = 0.5;  // a command not at the relay within this: unmatched [s]

std::string need(const fs::path& dir, const std::string& name) {
  const fs::path p = dir / name;
  if (!fs::is_regular_file(p)) {
    throw std::runtime_error(dir.string() + ": no " + name + " (a lab flight's run folder?)");
  }
  return p.string();
}

struct RelayRow {
  double t;
  Pulses pulses;
};
struct FrameRow {
  double t_true, t_sent;
};
struct StateRow {
  double receipt, stamp;
  long frame;
};

}  // namespace

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double at = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

ChainLatency measure_chain_latency(const std::string& run_dir) {
  const fs::path dir(run_dir);
  // Each plane's calibration, as the world's lab.yaml names its rc_gateway file.
  std::map<int, std::unique_ptr<rc::ChannelMap>> maps;
  {
    const core::ConfigNode lab = core::ConfigNode::load_file(need(dir, "lab.yaml"));
    const core::ConfigNode relays = lab["relays"];
    for (std::size_t i = 0; i < relays.size(); ++i) {
      const int plane = relays.at(i).integer_in_or("plane", 1, 1000, 0);
      maps[plane] = std::make_unique<rc::ChannelMap>(
          rc::load_gateway_settings(relays.at(i).string("rc_gateway")).calibration);
    }
  }
  std::map<int, std::vector<RelayRow>> relay;
  {
    const CsvTable t = read_csv(need(dir, "relay.csv"));
    for (std::size_t r = 0; r < t.rows(); ++r) {
      RelayRow row{t.column("t")[r], {}};
      for (std::size_t c = 0; c < 8; ++c) row.pulses[c] = t.column("ch" + std::to_string(c + 1))[r];
      relay[static_cast<int>(t.column("plane")[r])].push_back(row);
    }
  }
  std::map<std::pair<int, long>, std::vector<FrameRow>> frames;  // (plane, number) -> sends
  {
    const CsvTable t = read_csv(need(dir, "natnet_frames.csv"));
    for (std::size_t r = 0; r < t.rows(); ++r) {
      frames[{static_cast<int>(t.column("plane")[r]), std::lround(t.column("frame")[r])}].push_back(
          {t.column("t_true")[r], t.column("t_sent")[r]});
    }
  }
  std::map<int, std::vector<StateRow>> states;
  {
    const CsvTable t = read_csv(need(dir, "lab_states.csv"));
    for (std::size_t r = 0; r < t.rows(); ++r) {
      states[static_cast<int>(t.column("plane")[r])].push_back(
          {t.column("t_receipt")[r], t.column("stamp")[r], std::lround(t.column("frame")[r])});
    }
    for (auto& [plane, v] : states) {
      std::sort(v.begin(), v.end(),
                [](const StateRow& a, const StateRow& b) { return a.stamp < b.stamp; });
    }
  }
  // The agents' cycles: the state's stamp of each command time.
  std::map<std::pair<int, double>, double> stamp_of;
  {
    const CsvTable t = read_csv(need(dir, "estimates.csv"));
    for (std::size_t r = 0; r < t.rows(); ++r) {
      stamp_of[{static_cast<int>(t.column("plane")[r]), t.column("t")[r]}] = t.column("stamp")[r];
    }
  }
  const CsvTable commands = read_csv(need(dir, "commands.csv"));

  ChainLatency out;
  std::map<int, Pulses> previous;  // per plane, the last armed command's pulses
  for (std::size_t r = 0; r < commands.rows(); ++r) {
    const int plane = static_cast<int>(commands.column("plane")[r]);
    const double t_command = commands.column("t")[r];
    const auto m = maps.find(plane);
    if (m == maps.end() || commands.column("armed")[r] == 0.0) continue;
    ++out.commands;
    core::ActuatorCommand c;
    c.aileron = commands.column("aileron")[r];
    c.elevator = commands.column("elevator")[r];
    c.rudder = commands.column("rudder")[r];
    c.throttle = commands.column("throttle")[r];
    c.armed = true;
    const auto mapped = m->second->map(c);
    if (!mapped) continue;
    Pulses p{};
    for (std::size_t k = 0; k < m->second->count(); ++k) p[k] = (*mapped)[k];
    const bool changed = previous.count(plane) == 0 || previous[plane] != p;
    previous[plane] = p;
    if (!changed) continue;
    const auto stamp = stamp_of.find({plane, t_command});
    if (stamp == stamp_of.end()) continue;
    // The state that command was computed from, and the frame whose pose it was.
    const auto& sv = states[plane];
    const auto s = std::lower_bound(sv.begin(), sv.end(), stamp->second - kSameStamp,
                                    [](const StateRow& a, double t) { return a.stamp < t; });
    const bool state_found = s != sv.end() && std::abs(s->stamp - stamp->second) <= kSameStamp;
    // The first frame at the relay carrying the command's pulses after that state existed (the
    // command's own stamp is the time it is for, which a latency-compensating agent sets ahead).
    const auto& rows = relay[plane];
    const double from = state_found ? s->receipt : t_command;
    auto at = std::lower_bound(rows.begin(), rows.end(), from,
                               [](const RelayRow& a, double t) { return a.t < t; });
    if (at != rows.begin() && std::prev(at)->pulses == p) continue;  // already there: ambiguous
    ++out.changes;
    while (at != rows.end() && at->t <= from + kMaxCommandToRelay && at->pulses != p) ++at;
    if (!state_found || at == rows.end() || at->t > from + kMaxCommandToRelay) {
      ++out.unmatched;
      continue;
    }
    const auto f = frames.find({plane, s->frame});
    const FrameRow* sent = nullptr;
    if (f != frames.end()) {
      for (const FrameRow& x : f->second) {
        if (x.t_sent <= s->receipt + 1e-6) sent = &x;  // the latest send before the receipt
      }
    }
    if (sent == nullptr) {
      ++out.unmatched;
      continue;
    }
    out.samples.push_back({plane, sent->t_true, s->receipt, t_command, at->t, s->frame});
  }
  std::vector<double> latency;
  for (const ChainSample& x : out.samples) latency.push_back(x.latency());
  if (!latency.empty()) {
    out.median = quantile(latency, 0.5);
    out.p99 = quantile(latency, 0.99);
    out.max = quantile(latency, 1.0);
  }
  std::ofstream f(dir / "chain_latency.csv");
  if (!f) throw std::runtime_error("cannot write " + (dir / "chain_latency.csv").string());
  f << "t_true,plane,frame,t_state,t_command,t_relay,latency,true_to_state,state_to_command,"
       "command_to_relay\n";
  char line[256];
  for (const ChainSample& x : out.samples) {
    std::snprintf(line, sizeof line, "%.9g,%d,%ld,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.6g\n", x.t_true,
                  x.plane, x.frame, x.t_state, x.t_command, x.t_relay, x.latency(),
                  x.t_state - x.t_true, x.t_command - x.t_state, x.t_relay - x.t_command);
    f << line;
  }
  return out;
}

}  // namespace wingswarm::analysis
