#pragma once
// What the network tests share: a DDS domain and a run folder of the test's own, fly options,
// and reading what a flight left.

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "csv_table.hpp"
#include "swarm_launcher.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm {

namespace fs = std::filesystem;

inline int test_domain(int offset) { return 20 + static_cast<int>((getpid() * 7 + offset) % 200); }

inline std::string fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("wingswarm_net_" + name + "_" +
                                                  std::to_string(getpid()));
  fs::remove_all(d);
  return d.string();
}

inline analysis::FlyOptions fly_options(const std::string& name, int planes, double duration,
                                 const std::string& clock, int domain) {
  analysis::FlyOptions o;
  o.out_dir = fresh_dir(name);
  o.sets = {"scenario.name=box", "scenario.planes=" + std::to_string(planes),
            "scenario.duration=" + std::to_string(duration), "seed=1"};
  o.clock = clock;
  o.domain = domain;
  o.agent_exe = WINGSWARM_AGENT;
  o.world_exe = WINGSWARM_WORLD;
  o.progress = false;
  return o;
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline double yaml_number(const std::string& file, const std::string& key) {
  return core::ConfigNode::load_file(file).number(key);
}

inline std::uint64_t count_events(const std::string& dir, int event, int plane = 0) {
  const analysis::CsvTable e = analysis::read_csv(dir + "/events.csv");
  std::uint64_t n = 0;
  for (std::size_t r = 0; r < e.rows(); ++r) {
    if (e.column("event")[r] == event && (plane == 0 || e.column("plane")[r] == plane)) ++n;
  }
  return n;
}

}  // namespace wingswarm
