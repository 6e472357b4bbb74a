#pragma once
// QoS and transport choices. The numbers live in idl/qos/wingswarm_profiles.xml; this header
// names the profiles and the topics so that every process spells them the same way.

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <map>
#include <mutex>
#include <set>
#include <string>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/rtps/common/Guid.h>
#include <fastdds/rtps/common/InstanceHandle.h>

namespace wingswarm::dds {

/// Which transports a participant uses.
enum class Transport {
  kDefault,  ///< Fast DDS builtins: UDPv4 and shared memory (fast on one host)
  kUdpOnly,  ///< UDPv4 only: needed across network namespaces, containers and machines
};

/// Topic names. ROS 2 tools see a native topic named rt/<name>.
namespace topics {
inline constexpr const char* kState = "rt/wingswarm/state";
inline constexpr const char* kTrajectory = "rt/wingswarm/trajectory";
inline constexpr const char* kCommand = "rt/wingswarm/command";
inline constexpr const char* kStatus = "rt/wingswarm/status";
inline constexpr const char* kClock = "rt/wingswarm/clock";
inline constexpr const char* kRcLinkHealth = "rt/wingswarm/rc_link_health";
}  // namespace topics

/// Profile names in the XML file, one per topic (the same name for its writers and readers).
namespace profiles {
inline constexpr const char* kState = "wingswarm.state";
inline constexpr const char* kTrajectory = "wingswarm.trajectory";
inline constexpr const char* kCommand = "wingswarm.command";
inline constexpr const char* kStatus = "wingswarm.status";
inline constexpr const char* kClock = "wingswarm.clock";
inline constexpr const char* kRcLinkHealth = "wingswarm.rc_link_health";
/// Lockstep simulation: the same topics, reliable.
inline constexpr const char* kLockstepState = "wingswarm.lockstep.state";
inline constexpr const char* kLockstepTrajectory = "wingswarm.lockstep.trajectory";
inline constexpr const char* kLockstepCommand = "wingswarm.lockstep.command";
inline constexpr const char* kLockstepStatus = "wingswarm.lockstep.status";
}  // namespace profiles

/// The XML profiles file used when none is given: $WINGSWARM_QOS_FILE, else the source tree's.
std::string default_qos_file();

/// Loads an XML profiles file once per process (later calls with the same path do nothing).
/// @throws std::runtime_error naming the file if Fast DDS rejects it.
void load_profiles(const std::string& path);

/// Creates a writer from the named data-writer profile, with a listener of its matches (may be
/// null). @throws std::runtime_error on failure.
eprosima::fastdds::dds::DataWriter* create_writer(
    eprosima::fastdds::dds::Publisher* publisher, eprosima::fastdds::dds::Topic* topic,
    const std::string& profile, eprosima::fastdds::dds::DataWriterListener* listener = nullptr);

/// Creates a reader from the named data-reader profile. @throws std::runtime_error on failure.
eprosima::fastdds::dds::DataReader* create_reader(
    eprosima::fastdds::dds::Subscriber* subscriber, eprosima::fastdds::dds::Topic* topic,
    const std::string& profile, eprosima::fastdds::dds::DataReaderListener* listener);

/// Number of readers matched with a writer.
int matched_subscriptions(eprosima::fastdds::dds::DataWriter* writer);

/// The other participants an endpoint is matched with, kept from its matched-status callbacks
/// (Fast DDS 2.9 does not list matched endpoints): a participant's own endpoints, which match
/// each other, are left out. Thread-safe.
class MatchedParticipants {
 public:
  /// One remote endpoint matched (+1) or unmatched (-1); `own` is the local endpoint's GUID.
  void on_change(const eprosima::fastrtps::rtps::GUID_t& own,
                 const eprosima::fastdds::dds::InstanceHandle_t& remote, int change);
  /// The participants (GUID prefixes) with at least one endpoint matched now.
  std::set<eprosima::fastrtps::rtps::GuidPrefix_t> participants() const;

 private:
  mutable std::mutex mutex_;
  std::map<eprosima::fastrtps::rtps::GuidPrefix_t, int> endpoints_;  // per participant
};

}  // namespace wingswarm::dds
