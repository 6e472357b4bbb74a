#pragma once
// `wingswarm topic`: what is on the swarm's DDS bus, for a person or a script, in the spirit of
// `ros2 topic` and `ros2 bag`. Every topic of the swarm (idl/msg), any domain and participant
// profile:
//   list    the topics present, with their types and the participants writing and reading them
//   echo    every sample as a readable line, or as CSV (one header, one row per sample)
//   hz      per topic and agent: rate, shortest and longest gap between arrivals, longest gap
//           between stamps, per window and in total
//   record  every sample into a run folder (docs/run-folder.md) that `wingswarm report` reads
// Each reads with the topic's own QoS profile, so it matches what the swarm's processes write.

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace wingswarm::analysis {

/// Settings of one `wingswarm topic` command.
struct TopicOptions {
  int domain = 0;           ///< DDS domain
  std::string profile;      ///< participant profile (e.g. wingswarm.loopback); "": builtins
  double duration = 0.0;    ///< stop after this long [s]; 0: until stopped (list: 2 s)
  std::int64_t id = -1;     ///< echo, hz: only this agent id; -1: all
  bool csv = false;         ///< echo, hz: CSV instead of readable lines
  std::uint64_t count = 0;  ///< echo: stop after this many samples; 0: no limit
  double window = 1.0;      ///< hz: seconds between report lines
  std::string out_dir;      ///< record: the run folder (must not exist, or be empty)
  std::string config_file;  ///< record: the swarm's scenario file, copied as config.yaml
  std::string secure_dir;   ///< DDS Security folder (scripts/swarm_pki.sh); "": off
  std::string identity;     ///< its identity; "": recorder (reads only)
};

/// The swarm's topics by short name: state, trajectory, command, status, clock, rc_link_health.
const std::vector<std::string>& topic_names();
/// A short name or a full DDS name (rt/wingswarm/state) as the short name.
/// @throws std::invalid_argument naming the topics there are.
std::string topic_short_name(const std::string& name);

/// The commands: write to `out` until `stop`, the duration or the count; return an exit code.
/// @throws std::runtime_error (DDS), std::invalid_argument (a bad option).
int topic_list(const TopicOptions& options, std::FILE* out, const std::atomic<bool>& stop);
int topic_echo(const std::string& topic, const TopicOptions& options, std::FILE* out,
               const std::atomic<bool>& stop);
int topic_hz(const std::vector<std::string>& topics, const TopicOptions& options, std::FILE* out,
             const std::atomic<bool>& stop);
int topic_record(const TopicOptions& options, std::FILE* out, const std::atomic<bool>& stop);

}  // namespace wingswarm::analysis
