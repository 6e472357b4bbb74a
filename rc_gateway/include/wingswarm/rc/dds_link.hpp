#pragma once
// The gateway's DDS side: its plane's commands in (samples of other agents and malformed ones are
// dropped and counted), link health out.

#include <wingswarm/msg/CommandPubSubTypes.h>
#include <wingswarm/msg/RcLinkHealthPubSubTypes.h>

#include <atomic>
#include <cstdint>
#include <functional>

#include "wingswarm/dds/participant.hpp"
#include "wingswarm/rc/rc_gateway.hpp"

namespace wingswarm::rc {

/// A link-health sample as a message, stamped `stamp_s` on the swarm clock.
msg::RcLinkHealth to_msg(const LinkHealth& health, double stamp_s);

class DdsLink {
 public:
  using CommandCallback = std::function<void(const core::ActuatorCommand&)>;

  /// @throws std::runtime_error if a reader or writer cannot be created.
  DdsLink(dds::Participant& participant, core::AgentId agent_id, CommandCallback on_command);

  /// Publishes one health sample stamped with the system clock.
  bool publish(const LinkHealth& health);

  std::uint64_t commands_received() const { return received_.load(); }
  std::uint64_t commands_other_agents() const { return other_agents_.load(); }
  std::uint64_t commands_malformed() const { return malformed_.load(); }
  int matched_command_writers() const { return reader_.matched_writers(); }
  int matched_health_readers() const { return writer_.matched_readers(); }

 private:
  core::AgentId agent_id_;
  CommandCallback on_command_;
  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> other_agents_{0};
  std::atomic<std::uint64_t> malformed_{0};
  dds::Writer<msg::RcLinkHealthPubSubType> writer_;
  dds::Reader<msg::CommandPubSubType> reader_;
};

}  // namespace wingswarm::rc
