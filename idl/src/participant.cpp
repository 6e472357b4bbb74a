#include "wingswarm/dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <arpa/inet.h>

#include <fastdds/rtps/common/Locator.h>
#include <fastrtps/utils/IPLocator.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace wingswarm::dds {

namespace fdds = eprosima::fastdds::dds;

std::string plane_partition(std::uint32_t id) { return "plane" + std::to_string(id); }

namespace {

// A file of the security folder as Fast DDS wants it (an absolute file:// URI), checked readable
// here: the library's own message for a missing file is only "cannot create participant".
std::string security_file(const std::filesystem::path& path, const std::string& what) {
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
  if (ec || !std::ifstream(absolute).good()) {
    throw std::invalid_argument("security: cannot read " + what + " '" + path.string() +
                                "' (made by scripts/swarm_pki.sh)");
  }
  return "file://" + absolute.string();
}

}  // namespace

void apply_security(const SecuritySettings& security, fdds::DomainParticipantQos* qos) {
  if (!security.enabled()) return;
  const std::filesystem::path dir(security.dir);
  if (!std::filesystem::is_directory(dir)) {
    throw std::invalid_argument("security: '" + security.dir + "' is not a folder");
  }
  if (security.identity.empty() || security.identity.find('/') != std::string::npos ||
      !std::filesystem::is_directory(dir / security.identity)) {
    throw std::invalid_argument("security: no identity '" + security.identity + "' in '" +
                                security.dir + "' (scripts/swarm_pki.sh add makes one)");
  }
  const std::filesystem::path id = dir / security.identity;
  auto& p = qos->properties().properties();
  const auto set = [&p](const std::string& name, const std::string& value) {
    p.emplace_back(name, value);
  };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", security_file(dir / "ca.pem", "the CA"));
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate",
      security_file(id / "cert.pem", "the identity certificate"));
  set("dds.sec.auth.builtin.PKI-DH.private_key", security_file(id / "key.pem", "the private key"));
  if (std::filesystem::exists(dir / "crl.pem")) {
    set("dds.sec.auth.builtin.PKI-DH.identity_crl",
        security_file(dir / "crl.pem", "the revocation list"));
  }
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca",
      security_file(dir / "ca.pem", "the CA"));
  set("dds.sec.access.builtin.Access-Permissions.governance",
      security_file(dir / "governance.p7s", "the governance document"));
  set("dds.sec.access.builtin.Access-Permissions.permissions",
      security_file(id / "permissions.p7s", "the permissions document"));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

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
  apply_security(settings_.security, &qos);
  participant_ = factory->create_participant(settings_.domain_id, qos);
  if (participant_ == nullptr) {
    throw std::runtime_error(
        "cannot create DDS participant '" + settings_.name + "' in domain " +
        std::to_string(settings_.domain_id) +
        (settings_.security.enabled()
             ? " with identity '" + settings_.security.identity + "' of '" +
                   settings_.security.dir +
                   "': a certificate or permissions document that is expired, not yet valid, "
                   "revoked or not signed by ca.pem (scripts/swarm_pki.sh check tells which)"
             : std::string()));
  }
  fdds::PublisherQos pub = fdds::PUBLISHER_QOS_DEFAULT;
  if (!settings_.partition.empty()) {
    pub.partition().push_back(settings_.partition.c_str());
    if (!settings_.security.enabled()) pub.partition().push_back("");
  }
  // Every partition ("*") and the default one (""): samples of any plane and of plain tools.
  fdds::SubscriberQos sub = fdds::SUBSCRIBER_QOS_DEFAULT;
  sub.partition().push_back("");
  sub.partition().push_back("*");
  publisher_ = participant_->create_publisher(pub);
  subscriber_ = participant_->create_subscriber(sub);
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

fdds::Subscriber* Participant::subscriber(const std::string& partition) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = partition_subscribers_.find(partition); it != partition_subscribers_.end()) {
    return it->second;
  }
  fdds::SubscriberQos qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  qos.partition().push_back(partition.c_str());
  fdds::Subscriber* s = participant_->create_subscriber(qos);
  if (s == nullptr) {
    throw std::runtime_error("cannot create a subscriber of partition '" + partition + "'");
  }
  partition_subscribers_.emplace(partition, s);
  return s;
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
