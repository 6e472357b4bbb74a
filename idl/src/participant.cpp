#include "wingswarm/dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <arpa/inet.h>

#include <fastdds/rtps/common/Locator.h>
#include <fastrtps/utils/IPLocator.h>

#include <stdexcept>

namespace wingswarm::dds {

namespace fdds = eprosima::fastdds::dds;

Participant::Participant(const ParticipantSettings& settings) : settings_(settings) {
  if (settings_.domain_id < 0 || settings_.domain_id > 232) {
    throw std::invalid_argument("DDS domain id " + std::to_string(settings_.domain_id) +
                                " is outside 0..232");
  }
  load_profiles(settings_.qos_file.empty() ? default_qos_file() : settings_.qos_file);

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = factory->get_default_participant_qos();
  if (!settings_.profile.empty() &&
      factory->get_participant_qos_from_profile(settings_.profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::invalid_argument("no DDS participant profile '" + settings_.profile +
                                "' in the QoS file (e.g. wingswarm.default, wingswarm.udp, "
                                "wingswarm.loopback, wingswarm.initial_peers)");
  }
  qos.name(settings_.name);
  if (!settings_.initial_peers.empty()) {
    auto& peers = qos.wire_protocol().builtin.initialPeersList;
    peers.clear();
    for (const std::string& address : settings_.initial_peers) {
      in_addr parsed{};
      if (inet_pton(AF_INET, address.c_str(), &parsed) != 1) {
        throw std::invalid_argument("initial peer '" + address + "' is not an IPv4 address");
      }
      eprosima::fastrtps::rtps::Locator_t locator;  // port 0: the first participant ids' ports
      locator.kind = LOCATOR_KIND_UDPv4;
      eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, address);
      peers.push_back(locator);
    }
  }
  if (settings_.transport == Transport::kUdpOnly) {
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(
        std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
  }
  participant_ = factory->create_participant(settings_.domain_id, qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create DDS participant '" + settings_.name +
                             "' in domain " + std::to_string(settings_.domain_id));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    participant_->delete_contained_entities();
    factory->delete_participant(participant_);
    throw std::runtime_error("cannot create the publisher or subscriber of participant '" +
                             settings_.name + "'");
  }
}

Participant::~Participant() {
  // Writers and readers are owned by their RAII wrappers, which must be gone by now; whatever is
  // left (topics, publisher, subscriber) goes with the participant.
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

fdds::Topic* Participant::topic(const std::string& name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = topics_.find(name); it != topics_.end()) return it->second;
  if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK &&
      participant_->find_type(type.get_type_name()).empty()) {
    throw std::runtime_error("cannot register type '" + type.get_type_name() + "'");
  }
  fdds::Topic* topic =
      participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) {
    throw std::runtime_error("cannot create topic '" + name + "' of type '" +
                             type.get_type_name() + "'");
  }
  topics_.emplace(name, topic);
  return topic;
}

}  // namespace wingswarm::dds
