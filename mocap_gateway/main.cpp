// wingswarm-mocap: OptiTrack NatNet or VRPN stream to per-plane state on the DDS state topic.
// Runs until SIGINT or SIGTERM. Usage: wingswarm-mocap --config mocap_gateway/config/natnet.yaml

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>

#include "gateway.hpp"
#include "wingswarm/dds/security_options.hpp"
#include "gateway_config.hpp"

namespace {
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "signal handler needs a lock-free flag");
void on_signal(int /*signal*/) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wingswarm-mocap: motion-capture stream to per-plane state over DDS"};
  std::string config_file;
  int domain = -1;
  double stats_interval = 10.0;
  app.add_option("--config", config_file, "gateway YAML file")->required()->check(CLI::ExistingFile);
  app.add_option("--domain", domain, "DDS domain id (overrides dds.domain_id)")
      ->check(CLI::Range(0, 232));
  app.add_option("--stats-interval", stats_interval, "seconds between counter lines (0: never)")
      ->check(CLI::Range(0.0, 3600.0));
  wingswarm::dds::SecuritySettings security;
  wingswarm::dds::add_security_options(app, &security, "mocap_gateway");
  CLI11_PARSE(app, argc, argv);

  try {
    auto config = wingswarm::mocap::load_gateway_config(
        wingswarm::core::ConfigNode::load_file(config_file));
    if (domain >= 0) config.dds.domain_id = domain;
    config.dds.secure_dir = security.dir;
    config.dds.identity = security.identity;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    wingswarm::mocap::Gateway gateway(config);
    spdlog::info("wingswarm-mocap: {} source, {} planes, DDS domain {} ({})",
                 config.source == wingswarm::mocap::SourceKind::kNatNet ? "NatNet" : "VRPN",
                 config.planes.size(), config.dds.domain_id, config_file);
    auto last_stats = std::chrono::steady_clock::now();
    while (!g_stop.load()) {
      gateway.step(wingswarm::mocap::kPollInterval);
      const auto now = std::chrono::steady_clock::now();
      if (stats_interval > 0.0 &&
          std::chrono::duration<double>(now - last_stats).count() >= stats_interval) {
        spdlog::info("{}", gateway.summary());
        last_stats = now;
      }
    }
    spdlog::info("wingswarm-mocap: stopping; {}", gateway.summary());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingswarm-mocap: %s\n", e.what());
    return 1;
  }
  return 0;
}
