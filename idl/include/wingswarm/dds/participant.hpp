#pragma once
// A small RAII layer over Fast DDS 2.9: one Participant per process (or per simulated plane),
// typed Writers and Readers created from the XML QoS profiles of idl/qos. Every entity is checked
// on creation (a failure throws std::runtime_error naming the entity) and deleted in the
// destructor, in reverse order.

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "wingswarm/dds/qos.hpp"
#include "wingswarm/dds/security.hpp"

namespace wingswarm::dds {

/// Settings of one DDS participant.
struct ParticipantSettings {
  int domain_id = 0;                 ///< one DDS domain per swarm
  std::string name = "wingswarm";    ///< participant name shown by discovery tools
  std::string qos_file;              ///< Fast DDS XML profiles; empty: the project's default file
  Transport transport = Transport::kDefault;  ///< builtin (UDP + shared memory) or UDPv4 only
  /// A participant profile of the XML file (e.g. "wingswarm.udp"); empty: `transport` decides.
  std::string profile;
  /// IPv4 addresses where peers' participants may be (discovery without multicast): replaces the
  /// profile's initial peers; each address is tried for the first participant ids on its host.
  std::vector<std::string> initial_peers;
  /// The partition of every writer of this participant (plane_partition(i), kWorldPartition, ...);
  /// empty: the default partition only. Without security the writers are in the default partition
  /// too, so that plain DDS tools (ROS 2's, Fast DDS's) still see them.
  std::string partition;
  SecuritySettings security;
};

/// Sets the DDS Security properties of `qos` from `security` (nothing if it is off).
/// @throws std::invalid_argument naming the file that is missing or unreadable.
void apply_security(const SecuritySettings& security, eprosima::fastdds::dds::DomainParticipantQos* qos);

/// One DDS domain participant with one publisher and one subscriber, and the topics it uses.
class Participant {
 public:
  /// @throws std::runtime_error if the profiles cannot be loaded or an entity cannot be created.
  explicit Participant(const ParticipantSettings& settings);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// The topic of that name, created (and its type registered) on first use.
  eprosima::fastdds::dds::Topic* topic(const std::string& name,
                                       eprosima::fastdds::dds::TypeSupport type);

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  /// The subscriber of every partition (and of the default one): for samples of any plane.
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  /// A subscriber of one partition only (created on first use): for one plane's samples.
  eprosima::fastdds::dds::Subscriber* subscriber(const std::string& partition);
  const ParticipantSettings& settings() const { return settings_; }

 private:
  ParticipantSettings settings_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::map<std::string, eprosima::fastdds::dds::Subscriber*> partition_subscribers_;
};

/// A typed data writer. PubSubType is a fastddsgen TopicDataType (e.g. msg::StatePubSubType).
template <class PubSubType>
class Writer {
 public:
  using Sample = typename PubSubType::type;

  /// @param profile data-writer profile name in the XML file (e.g. "wingswarm.state").
  Writer(Participant& participant, const std::string& topic_name, const std::string& profile)
      : participant_(participant) {
    auto* topic = participant.topic(topic_name,
                                    eprosima::fastdds::dds::TypeSupport(new PubSubType()));
    writer_ = create_writer(participant.publisher(), topic, profile, &listener_);
  }
  ~Writer() {
    writer_->set_listener(nullptr);
    participant_.publisher()->delete_datawriter(writer_);
  }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Publishes one sample; false if the middleware refused it.
  bool write(const Sample& sample) {
    // DataWriter::write takes a non-const pointer but does not modify the sample.
    return writer_->write(const_cast<Sample*>(&sample));  // NOLINT(cppcoreguidelines-pro-type-const-cast)
  }

  /// Number of readers currently matched (discovered and compatible).
  int matched_readers() const { return matched_subscriptions(writer_); }
  /// Other participants with a reader matched with this writer.
  std::set<eprosima::fastrtps::rtps::GuidPrefix_t> matched_participants() const {
    return listener_.matched.participants();
  }
  /// The writer's handle, as readers see it in SampleInfo::publication_handle.
  eprosima::fastdds::dds::InstanceHandle_t handle() const { return writer_->get_instance_handle(); }

 private:
  class Listener : public eprosima::fastdds::dds::DataWriterListener {
   public:
    void on_publication_matched(eprosima::fastdds::dds::DataWriter* writer,
                                const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
      matched.on_change(writer->guid(), s.last_subscription_handle, s.current_count_change);
    }
    MatchedParticipants matched;
  };

  Participant& participant_;
  Listener listener_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
};

/// A typed data reader that calls a callback for every valid sample, on the middleware's thread.
template <class PubSubType>
class Reader {
 public:
  using Sample = typename PubSubType::type;
  using Callback = std::function<void(const Sample&, const eprosima::fastdds::dds::SampleInfo&)>;

  /// @param partition empty: samples of every partition; else that partition's only.
  Reader(Participant& participant, const std::string& topic_name, const std::string& profile,
         Callback on_sample, const std::string& partition = {})
      : subscriber_(partition.empty() ? participant.subscriber()
                                      : participant.subscriber(partition)),
        listener_(std::move(on_sample)) {
    auto* topic = participant.topic(topic_name,
                                    eprosima::fastdds::dds::TypeSupport(new PubSubType()));
    reader_ = create_reader(subscriber_, topic, profile, &listener_);
  }
  ~Reader() {
    reader_->set_listener(nullptr);
    subscriber_->delete_datareader(reader_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Samples handed to the callback so far.
  std::uint64_t received() const { return listener_.received.load(); }
  /// Writers currently matched.
  int matched_writers() const { return listener_.matched.load(); }
  /// Other participants with a writer matched with this reader.
  std::set<eprosima::fastrtps::rtps::GuidPrefix_t> matched_participants() const {
    return listener_.participants.participants();
  }

 private:
  class Listener : public eprosima::fastdds::dds::DataReaderListener {
   public:
    explicit Listener(Callback callback) : callback_(std::move(callback)) {}
    void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
      Sample sample;
      eprosima::fastdds::dds::SampleInfo info;
      while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        ++received;
        if (callback_) callback_(sample, info);
      }
    }
    void on_subscription_matched(
        eprosima::fastdds::dds::DataReader* reader,
        const eprosima::fastdds::dds::SubscriptionMatchedStatus& status) override {
      matched.store(status.current_count);
      participants.on_change(reader->guid(), status.last_publication_handle,
                             status.current_count_change);
    }
    std::atomic<std::uint64_t> received{0};
    std::atomic<int> matched{0};
    MatchedParticipants participants;

   private:
    Callback callback_;
  };

  eprosima::fastdds::dds::Subscriber* subscriber_;
  Listener listener_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

}  // namespace wingswarm::dds
