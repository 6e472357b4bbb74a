// libFuzzer target for the NatNet parsers: any datagram, parsed as every message type in every
// supported layout. The sanitizers report any read past the buffer; the checks below report a
// parse that claims more content than the bytes can hold.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "natnet_protocol.hpp"

namespace natnet = wingswarm::mocap::natnet;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> datagram(data, size);
  natnet::Packet packet;
  const bool framed = natnet::split_packet(datagram, packet) == natnet::ParseError::kNone;
  if (framed && packet.payload.size() + natnet::kHeaderBytes != size) std::abort();
  // Also the raw bytes after a (possibly lying) header, as a parser behind a bad split would see.
  const auto payload = framed ? packet.payload : datagram.subspan(size < 4 ? size : 4);
  static constexpr natnet::Version kVersions[] = {
      {3, 0, 0, 0}, {3, 1, 0, 0}, {4, 0, 0, 0}, {4, 1, 0, 0}, {4, 2, 0, 0}};
  for (const auto& v : kVersions) {
    natnet::FrameOfData frame;
    if (natnet::parse_frame_of_data(payload, v, frame) == natnet::ParseError::kNone &&
        frame.rigid_bodies.size() * natnet::kRigidBodyBytes > payload.size()) {
      std::abort();
    }
    natnet::ModelDefinitions defs;
    if (natnet::parse_model_definitions(payload, v, defs) == natnet::ParseError::kNone) {
      std::size_t name_bytes = 0;
      for (const auto& d : defs.rigid_bodies) name_bytes += d.name.size() + 1 + 20;
      if (name_bytes > payload.size()) std::abort();
    }
  }
  natnet::ServerInfo info;
  if (natnet::parse_server_info(payload, info) == natnet::ParseError::kNone &&
      payload.size() != natnet::kServerInfoBytes) {
    std::abort();
  }
  natnet::ClientHello hello;
  if (natnet::parse_client_hello(payload, hello) == natnet::ParseError::kNone &&
      (payload.size() != natnet::kClientHelloBytes || hello.application_name.size() > 255)) {
    std::abort();
  }
  natnet::EchoResponse echo;
  if (natnet::parse_echo_response(payload, echo) == natnet::ParseError::kNone &&
      payload.size() != natnet::kEchoResponseBytes) {
    std::abort();
  }
  return 0;
}
