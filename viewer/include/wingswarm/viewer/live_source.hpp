#pragma once
// The live swarm: a read-only DDS participant on the swarm's domain that reads state, trajectory,
// status, RC link health and the lockstep clock into a LiveSwarm. It writes nothing, and its
// readers are best effort with bounded queues (profile "wingswarm.view"), so that no agent ever
// waits for it: a slow viewer loses samples, never slows a writer.

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "wingswarm/dds/security.hpp"
#include "wingswarm/viewer/swarm_view.hpp"

namespace wingswarm::viewer {

/// The data-reader profile of every viewer reader (idl/qos/wingswarm_profiles.xml).
inline constexpr const char* kViewReaderProfile = "wingswarm.view";

struct LiveSourceSettings {
  int domain = 0;        ///< DDS domain of the swarm
  std::string profile;   ///< participant profile (e.g. wingswarm.loopback); empty: default
  std::string qos_file;  ///< Fast DDS XML profiles; empty: the project's
  std::vector<std::string> peers;  ///< initial peers (hosts without multicast)
  /// DDS Security; its identity defaults to "recorder" (swarm_pki.sh: reads all, writes none).
  dds::SecuritySettings security;
  LiveSettings model;
};

/// Reads the swarm's topics; frame() may be called from any thread.
class LiveSource {
 public:
  /// @throws std::runtime_error if the participant or a reader cannot be created.
  explicit LiveSource(const LiveSourceSettings& settings);
  ~LiveSource();
  LiveSource(const LiveSource&) = delete;
  LiveSource& operator=(const LiveSource&) = delete;

  /// The swarm now; `now` is the steady clock [s] (steady_seconds()).
  Frame frame(double now) const;
  /// Samples received on all topics.
  std::uint64_t received() const;

 private:
  struct Readers;
  mutable std::mutex mutex_;
  LiveSwarm swarm_;
  std::unique_ptr<Readers> readers_;
};

/// Seconds of a steady clock, the time base of LiveSource and the replay clock.
double steady_seconds();

}  // namespace wingswarm::viewer
