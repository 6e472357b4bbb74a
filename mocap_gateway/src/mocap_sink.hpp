#pragma once
// What a motion-capture client hands to the gateway: rigid bodies as they arrive, NatNet model
// names, and server restarts (new connection or new time base).

#include <cstdint>
#include <map>
#include <string>

#include "plane_trackers.hpp"

namespace wingswarm::mocap {

/// Receiver of a client's events, called on the client's (the gateway's) thread.
class MocapSink {
 public:
  virtual ~MocapSink() = default;
  virtual void on_rigid_body(const RigidBodyObservation& body) = 0;
  virtual void on_rigid_body_names(const std::map<std::int32_t, std::string>& names) = 0;
  virtual void on_source_restart() = 0;
};

}  // namespace wingswarm::mocap
