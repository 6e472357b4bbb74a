#pragma once
// DDS Security settings and the partitions that access control grants, without Fast DDS headers
// (every executable's options hold them). See docs/security.md.

#include <cstdint>
#include <string>

namespace wingswarm::dds {

/// DDS Security (PKI-DH authentication, permissions access control, AES-GCM-GMAC): the folder
/// that scripts/swarm_pki.sh made and this participant's identity in it. See docs/security.md.
struct SecuritySettings {
  std::string dir;       ///< empty: security off
  std::string identity;  ///< sub-folder of `dir`: agentI, rc_gatewayI, sim_world, mocap_gateway, recorder
  bool enabled() const { return !dir.empty(); }
};

/// The DDS partition of plane `id`'s writers (plans, commands, status, RC link health). Readers
/// that act on one plane's samples read that partition only, so that access control, which grants
/// partitions, decides who may speak for a plane.
std::string plane_partition(std::uint32_t id);
/// The partitions of the simulated world's writers and of the motion-capture gateway's.
inline constexpr const char* kWorldPartition = "world";
inline constexpr const char* kMocapPartition = "mocap";

}  // namespace wingswarm::dds
