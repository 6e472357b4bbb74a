// A rogue DDS participant for the network tests: it publishes on the swarm's trajectory topic,
// twenty times a second for --seconds, plans that agents must drop and count: NaN knots,
// more knots than the swarm's bound, stamps far in the future, plans under a real plane's id (a
// second writer claiming it) and plan numbers that go backwards. Raw Fast DDS, its own types
// (tests/network/rogue/Trajectory.idl), so that it can put on the wire what the swarm's own
// types refuse to.
//   rogue_participant --domain D --seconds S [--epoch E] [--impostor-id N]
//                     [--qos-file XML --profile NAME]  (the swarm's transports, to be heard)

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "TrajectoryPubSubTypes.h"

namespace fdds = eprosima::fastdds::dds;

namespace {

wingswarm::msg::Time stamp_of(double seconds) {
  wingswarm::msg::Time t;
  t.sec(static_cast<int32_t>(std::floor(seconds)));
  t.nanosec(static_cast<uint32_t>((seconds - std::floor(seconds)) * 1e9));
  return t;
}

wingswarm::msg::Trajectory plan(std::uint32_t id, std::uint32_t number, double stamp, int knots) {
  wingswarm::msg::Trajectory m;
  m.agent_id(id);
  m.stamp(stamp_of(stamp));
  m.plan_start(stamp_of(stamp));
  m.plan_number(number);
  m.tube_radius(0.35f);
  std::vector<wingswarm::msg::TrajectoryKnot> k(static_cast<std::size_t>(knots));
  for (int i = 0; i < knots; ++i) {
    k[static_cast<std::size_t>(i)].t(0.1f * static_cast<float>(i));
    k[static_cast<std::size_t>(i)].position({0.4f * static_cast<float>(i) - 2.0f, 0.0f, 2.3f});
    k[static_cast<std::size_t>(i)].velocity_w({4.0f, 0.0f, 0.0f});
  }
  m.knots(k);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  int domain = 0;
  double seconds = 10.0, epoch = 0.0;
  std::uint32_t impostor = 2;
  std::string qos_file, profile;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--domain") domain = std::atoi(argv[i + 1]);
    else if (a == "--seconds") seconds = std::atof(argv[i + 1]);
    else if (a == "--epoch") epoch = std::atof(argv[i + 1]);
    else if (a == "--impostor-id") impostor = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    else if (a == "--qos-file") qos_file = argv[i + 1];
    else if (a == "--profile") profile = argv[i + 1];
    else {
      std::fprintf(stderr, "rogue_participant: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos = factory->get_default_participant_qos();
  if (!qos_file.empty() &&
      (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK ||
       factory->get_participant_qos_from_profile(profile, pqos) != ReturnCode_t::RETCODE_OK)) {
    std::fprintf(stderr, "rogue_participant: cannot use profile %s of %s\n", profile.c_str(),
                 qos_file.c_str());
    return 2;
  }
  pqos.name("rogue");
  fdds::DomainParticipant* participant = factory->create_participant(domain, pqos);
  if (participant == nullptr) return 3;
  fdds::TypeSupport type(new wingswarm::msg::TrajectoryPubSubType());
  type.register_type(participant);
  fdds::Topic* topic =
      participant->create_topic("rt/wingswarm/trajectory", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  // In every plane's partition (as no participant of the swarm may be), and the default one.
  fdds::PublisherQos pubqos = fdds::PUBLISHER_QOS_DEFAULT;
  for (int plane = 1; plane <= 9; ++plane) {
    pubqos.partition().push_back(("plane" + std::to_string(plane)).c_str());
  }
  pubqos.partition().push_back("");
  fdds::Publisher* publisher = participant->create_publisher(pubqos);
  fdds::DataWriterQos wqos = fdds::DATAWRITER_QOS_DEFAULT;
  wqos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
  wqos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wqos.history().depth = 1;
  fdds::DataWriter* writer = publisher->create_datawriter(topic, wqos);
  if (topic == nullptr || publisher == nullptr || writer == nullptr) return 3;
  std::printf("rogue_participant: type %s on domain %d\n", type.get_type_name().c_str(), domain);
  const auto start = std::chrono::steady_clock::now();
  int sent[5] = {0, 0, 0, 0, 0};
  for (int i = 0;; ++i) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > seconds) break;
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() -
        epoch;
    wingswarm::msg::Trajectory m;
    switch (i % 5) {
      case 0: {  // NaN
        m = plan(9, static_cast<std::uint32_t>(i), now, 11);
        auto k = m.knots();
        k[3].position({std::nanf(""), 0.0f, 2.0f});
        m.knots(k);
        break;
      }
      case 1: m = plan(8, static_cast<std::uint32_t>(i), now, 60); break;         // oversized
      case 2: m = plan(7, static_cast<std::uint32_t>(i), now + 1e5, 11); break;  // far future
      case 3: m = plan(impostor, 100000u + static_cast<std::uint32_t>(i), now, 11); break;
      case 4: m = plan(6, static_cast<std::uint32_t>(100000 - i), now, 11); break;  // backwards
    }
    if (writer->write(&m)) ++sent[i % 5];
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::printf("rogue_participant: sent %d NaN, %d oversized, %d far-future, %d impostor, %d "
              "backwards\n", sent[0], sent[1], sent[2], sent[3], sent[4]);
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return 0;
}
