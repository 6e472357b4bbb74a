#include "wingswarm/dds/qos.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <cstdlib>
#include <mutex>
#include <set>
#include <stdexcept>

namespace wingswarm::dds {

namespace fdds = eprosima::fastdds::dds;

std::string default_qos_file() {
  if (const char* env = std::getenv("WINGSWARM_QOS_FILE"); env != nullptr && *env != '\0') {
    return env;
  }
  return WINGSWARM_DEFAULT_QOS_FILE;
}

void load_profiles(const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(path) != 0) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot load Fast DDS XML profiles from '" + path + "'");
  }
  loaded.insert(path);
}

fdds::DataWriter* create_writer(fdds::Publisher* publisher, fdds::Topic* topic,
                                const std::string& profile, fdds::DataWriterListener* listener) {
  fdds::DataWriter* writer = publisher->create_datawriter_with_profile(
      topic, profile, listener,
      listener != nullptr ? fdds::StatusMask::publication_matched() : fdds::StatusMask::none());
  if (writer == nullptr) {
    throw std::runtime_error("cannot create a data writer on '" + topic->get_name() +
                             "' with profile '" + profile + "'");
  }
  return writer;
}

fdds::DataReader* create_reader(fdds::Subscriber* subscriber, fdds::Topic* topic,
                                const std::string& profile,
                                fdds::DataReaderListener* listener) {
  fdds::DataReader* reader = subscriber->create_datareader_with_profile(
      topic, profile, listener, fdds::StatusMask::data_available() <<
                                    fdds::StatusMask::subscription_matched());
  if (reader == nullptr) {
    throw std::runtime_error("cannot create a data reader on '" + topic->get_name() +
                             "' with profile '" + profile + "'");
  }
  return reader;
}

int matched_subscriptions(fdds::DataWriter* writer) {
  fdds::PublicationMatchedStatus status;
  writer->get_publication_matched_status(status);
  return status.current_count;
}

void MatchedParticipants::on_change(const eprosima::fastrtps::rtps::GUID_t& own,
                                    const fdds::InstanceHandle_t& remote, int change) {
  const eprosima::fastrtps::rtps::GUID_t guid = eprosima::fastrtps::rtps::iHandle2GUID(remote);
  if (guid.guidPrefix == own.guidPrefix || change == 0) return;
  std::lock_guard<std::mutex> lock(mutex_);
  int& n = endpoints_[guid.guidPrefix];
  n += change;
  if (n <= 0) endpoints_.erase(guid.guidPrefix);
}

std::set<eprosima::fastrtps::rtps::GuidPrefix_t> MatchedParticipants::participants() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::set<eprosima::fastrtps::rtps::GuidPrefix_t> out;
  for (const auto& [prefix, n] : endpoints_) out.insert(prefix);
  return out;
}

}  // namespace wingswarm::dds
