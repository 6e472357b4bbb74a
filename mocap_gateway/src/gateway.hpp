#pragma once
// The motion-capture gateway: one client (NatNet or VRPN) feeding the planes' estimators, whose
// states are published on the DDS state topic at the stream's rate. A watchdog marks a plane
// invalid once it has been silent for silence_timeout. Single-threaded: run() loops on poll()
// with a short timeout, so silence is noticed within about kPollInterval.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>

#include "gateway_config.hpp"
#include "mocap_sink.hpp"
#include "natnet_client.hpp"
#include "plane_trackers.hpp"
#include "vrpn_client.hpp"

namespace wingswarm::dds {
class Participant;
}

namespace wingswarm::mocap {

/// What the gateway published.
struct GatewayCounters {
  std::uint64_t published = 0;       ///< state samples written
  std::uint64_t write_failures = 0;  ///< samples the middleware refused
  std::uint64_t invalid_published = 0;  ///< of which not kValid / kFirstFrame
  std::uint64_t restarts = 0;        ///< server restarts or new connections
};

/// Swarm clock in real-time mode: the system clock [s since the Unix epoch].
double system_clock_seconds();

/// Longest wait in one poll [s]: bounds how late silence is noticed.
inline constexpr double kPollInterval = 0.002;

class Gateway final : private MocapSink {
 public:
  /// Creates the client's sockets and the DDS participant and writer.
  /// @throws std::runtime_error (DDS), std::system_error (sockets), std::invalid_argument.
  explicit Gateway(const GatewayConfig& config,
                   std::function<double()> clock = system_clock_seconds);
  ~Gateway() override;
  Gateway(const Gateway&) = delete;
  Gateway& operator=(const Gateway&) = delete;

  /// Runs until `stop` becomes true (checked at least every kPollInterval).
  void run(const std::atomic<bool>& stop);
  /// One iteration: waits at most `max_wait` [s] for the stream, publishes what is due.
  void step(double max_wait);

  const GatewayCounters& counters() const noexcept { return counters_; }
  const PlaneTrackers& planes() const noexcept { return planes_; }
  /// The NatNet client, or nullptr when reading VRPN (and the other way round).
  const NatNetClient* natnet() const noexcept { return natnet_.get(); }
  const VrpnClient* vrpn() const noexcept { return vrpn_.get(); }
  /// One line of counters for the log.
  std::string summary() const;

 private:
  void on_rigid_body(const RigidBodyObservation& body) override;
  void on_rigid_body_names(const std::map<std::int32_t, std::string>& names) override;
  void on_source_restart() override;
  void publish(const core::MeasuredState& s);
  /// Whether the stream delivered anything within the silence timeout (VRPN: and is connected).
  bool stream_alive(double now) const;

  struct Dds;
  GatewayConfig config_;
  std::function<double()> clock_;
  PlaneTrackers planes_;
  std::unique_ptr<NatNetClient> natnet_;
  std::unique_ptr<VrpnClient> vrpn_;
  std::unique_ptr<Dds> dds_;
  GatewayCounters counters_;
};

}  // namespace wingswarm::mocap
