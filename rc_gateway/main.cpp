// rc_gateway: forwards one plane's commands from DDS to the Arduino PPM relay over a serial port
// (MSP v2 MSP_SET_RAW_RC at 50 Hz), enforces the failsafe policy, publishes link health.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <exception>
#include <thread>

#include "rc_shared/uart_baud.hpp"
#include "wingswarm/dds/participant.hpp"
#include "wingswarm/dds/security_options.hpp"
#include "wingswarm/rc/dds_link.hpp"
#include "wingswarm/rc/gateway_runner.hpp"
#include "wingswarm/rc/gateway_settings.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*signal*/) { g_stop.store(true); }

const char* state_name(wingswarm::rc::LinkState s) {
  switch (s) {
    case wingswarm::rc::LinkState::kDisarmed:
      return "disarmed";
    case wingswarm::rc::LinkState::kArmed:
      return "armed";
    case wingswarm::rc::LinkState::kHold:
      return "hold";
    case wingswarm::rc::LinkState::kFailsafe:
      return "FAILSAFE";
  }
  return "?";
}
}  // namespace

int main(int argc, char** argv) {
  namespace rc = wingswarm::rc;
  CLI::App app{"rc_gateway: one plane's commands to the PPM relay over MSP v2"};
  std::string config;
  std::string port;
  int agent_id = -1;
  std::uint32_t baud = 0;
  int domain = -1;
  double stats_interval = 10.0;
  app.add_option("-c,--config", config, "gateway YAML file (see rc_gateway/config)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--domain", domain, "DDS domain id, overrides dds.domain")
      ->check(CLI::Range(0, 232));
  app.add_option("--stats-interval", stats_interval, "seconds between summary lines")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--port", port, "serial port, overrides serial.port");
  app.add_option("--agent-id", agent_id, "plane to forward, overrides agent_id")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--baud", baud, "serial rate [baud], overrides serial.baud");
  wingswarm::dds::SecuritySettings security;
  wingswarm::dds::add_security_options(app, &security, "rc_gateway<agent id>");
  CLI11_PARSE(app, argc, argv);

  try {
    auto settings = rc::load_gateway_settings(config);
    if (!port.empty()) settings.serial_port = port;
    if (domain >= 0) settings.domain_id = domain;
    if (agent_id >= 0) settings.agent_id = static_cast<wingswarm::core::AgentId>(agent_id);
    if (baud != 0) {
      if (!rc::baud_reachable(rc::kRelayCpuHz, baud)) {
        throw std::invalid_argument("--baud " + std::to_string(baud) +
                                    ": the relay's 8 MHz UART cannot make this rate");
      }
      settings.baud = baud;
    }
    spdlog::info("rc_gateway {}:\n{}", config, rc::describe(settings));

    rc::RcGateway gateway(settings);
    rc::SerialPort serial(settings.serial_port, settings.baud);
    wingswarm::dds::ParticipantSettings ps;
    ps.domain_id = settings.domain_id;
    ps.name = "rc_gateway_" + std::to_string(settings.agent_id);
    ps.transport = settings.udp_only ? wingswarm::dds::Transport::kUdpOnly
                                     : wingswarm::dds::Transport::kDefault;
    ps.partition = wingswarm::dds::plane_partition(settings.agent_id);
    ps.security = security;
    if (ps.security.enabled() && ps.security.identity.empty()) {
      ps.security.identity = "rc_gateway" + std::to_string(settings.agent_id);
    }
    wingswarm::dds::Participant participant(ps);

    std::unique_ptr<rc::DdsLink> link;
    rc::LinkState last_state = rc::LinkState::kDisarmed;
    rc::GatewayRunner runner(gateway, serial, [&](const rc::LinkHealth& h) {
      if (link) link->publish(h);
      if (h.state != last_state) {
        spdlog::log(h.state == rc::LinkState::kFailsafe ? spdlog::level::warn : spdlog::level::info,
                    "link {} -> {} (frames sent {}, acknowledged {})", state_name(last_state),
                    state_name(h.state), h.frames_sent, h.frames_acknowledged);
        last_state = h.state;
      }
    });
    link = std::make_unique<rc::DdsLink>(
        participant, settings.agent_id,
        [&](const wingswarm::core::ActuatorCommand& c) { runner.submit(c); });

    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::exception_ptr failure;
    std::jthread loop([&](std::stop_token stop) {
      try {
        runner.run(stop);
      } catch (...) {
        failure = std::current_exception();
        g_stop.store(true);
      }
    });
    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(stats_interval));
    auto next_report = std::chrono::steady_clock::now() + period;
    while (!g_stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));  // signal polling, not sync
      if (std::chrono::steady_clock::now() >= next_report) {
        next_report += period;
        const auto h = runner.health();
        const auto c = runner.counters();
        // No acknowledgement yet: there is no round trip to show (not 0, not -1).
        const std::string rtt = h.round_trip_time_s < 0.0
                                    ? std::string("none")
                                    : fmt::format("{:.1f} ms", h.round_trip_time_s * 1e3);
        spdlog::info(
            "{}: sent {} acked {} rtt {}; commands {} (other agents {}, malformed {}, "
            "dropped {}); serial garbage {} B, overruns {}",
            state_name(h.state), h.frames_sent, h.frames_acknowledged, rtt,
            link->commands_received(), link->commands_other_agents(), link->commands_malformed(),
            c.commands_duplicate + c.commands_invalid + c.commands_too_old,
            runner.decoder_stats().garbage_bytes, runner.overruns());
      }
    }
    loop.request_stop();
    loop.join();
    link.reset();
    if (failure) std::rethrow_exception(failure);
  } catch (const std::exception& e) {
    spdlog::error("rc_gateway: {}", e.what());
    return 1;
  }
  return 0;
}
