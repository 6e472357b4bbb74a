#include "wingswarm/rc/dds_link.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

#include "wingswarm/dds/conversions.hpp"
#include "wingswarm/dds/qos.hpp"

namespace wingswarm::rc {

static_assert(static_cast<int>(LinkState::kDisarmed) == msg::RcLinkState::kDisarmed);
static_assert(static_cast<int>(LinkState::kArmed) == msg::RcLinkState::kArmed);
static_assert(static_cast<int>(LinkState::kHold) == msg::RcLinkState::kHold);
static_assert(static_cast<int>(LinkState::kFailsafe) == msg::RcLinkState::kFailsafe);

msg::RcLinkHealth to_msg(const LinkHealth& h, double stamp_s) {
  msg::RcLinkHealth m;
  m.agent_id(h.agent_id);
  m.stamp(dds::to_msg_time(stamp_s));
  m.frames_sent(h.frames_sent);
  m.frames_acknowledged(h.frames_acknowledged);
  m.round_trip_time(h.round_trip_time_s);
  m.last_ack_age(h.last_ack_age_s);
  m.link_state(static_cast<std::uint8_t>(h.state));
  // The configured channels only: a reader sees how many the relay gets.
  const std::size_t n = std::min<std::size_t>({h.channel_count, h.channels.size(), 8});
  m.channels(std::vector<std::uint16_t>(h.channels.begin(),
                                        h.channels.begin() + static_cast<std::ptrdiff_t>(n)));
  return m;
}

DdsLink::DdsLink(dds::Participant& participant, core::AgentId agent_id, CommandCallback on_command)
    : agent_id_(agent_id),
      on_command_(std::move(on_command)),
      writer_(participant, dds::topics::kRcLinkHealth, dds::profiles::kRcLinkHealth),
      reader_(participant, dds::topics::kCommand, dds::profiles::kCommand,
              [this](const msg::Command& m, const eprosima::fastdds::dds::SampleInfo&) {
                if (m.agent_id() != agent_id_) {
                  ++other_agents_;
                  return;
                }
                const auto command = dds::from_msg(m);
                if (!command) {
                  ++malformed_;
                  return;
                }
                ++received_;
                if (on_command_) on_command_(*command);
              },
              // This plane's partition only: access control admits only its agent there.
              dds::plane_partition(agent_id)) {}

bool DdsLink::publish(const LinkHealth& health) {
  const double now =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  return writer_.write(to_msg(health, now));
}

}  // namespace wingswarm::rc
