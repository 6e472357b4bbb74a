#pragma once
// A network lab on this machine for distributed flights (`wingswarm fly --hosts netns`): the world
// and every agent as its own host, one Linux network namespace each, joined by veth links to a
// bridge in a namespace of its own; faults injected by nftables rules inside the hosts (loss per
// host and direction, on plan, state or command traffic) and by taking a host's link down.
// Everything is made by the lab and removed by its destructor; a lab whose process died (SIGKILL)
// is removed by the next one (`remove_stale_labs`). Needs root, iproute2 and nftables.

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "wingswarm/agent/swarm_config.hpp"

namespace wingswarm::analysis {

/// The traffic a host's rules can tell apart. DDS user data goes to odd ports of the domain's range
/// (7400 + 250 domain + 11 + 2 participant id), discovery to even ones; the sender's address says
/// who sent it: between agents it is plans, from the world state (and clock), to the world
/// commands and status.
struct HostAddresses {
  std::string world;                 ///< the world's address
  std::vector<std::string> agents;   ///< agent id i's address at [i - 1]
  int domain = 0;
};

/// The nftables ruleset (table inet wingswarm_loss) of one host: on agent `agent`'s host the loss of
/// `network` where it applies to that agent, every rule counted (`<traffic>_<in|out>_seen`, then
/// `..._dropped`); `block_multicast` drops every multicast datagram the host sends (discovery by
/// initial peers only). On the world's host (agent 0) only the multicast block. Empty when the host
/// needs no rule. nftables' random numbers come from the kernel: the drop pattern is not seeded.
std::string host_ruleset(const agent::NetworkSettings& network, const HostAddresses& addresses,
                         int agent, bool block_multicast);

/// @throws std::invalid_argument unless `address` is a dotted IPv4 address.
void check_ipv4(const std::string& address);

/// Counters of a ruleset as `nft list table inet wingswarm_loss` prints them: comment -> packets.
std::map<std::string, std::uint64_t> parse_rule_counters(const std::string& listing);

class NetLab {
 public:
  /// Hosts 0 (the world) to agents, addressed 10.77.0.(host + 1)/24. With `multicast`, each host
  /// routes 224.0.0.0/4 over its link and the bridge floods multicast; without, hosts have no
  /// multicast route at all. @throws std::runtime_error naming the command that failed (after
  /// removing whatever was made).
  NetLab(int agents, bool multicast);
  ~NetLab();
  NetLab(const NetLab&) = delete;
  NetLab& operator=(const NetLab&) = delete;

  int hosts() const { return hosts_; }
  const std::string& ns(int host) const { return names_.at(static_cast<std::size_t>(host)); }
  std::string address(int host) const;
  HostAddresses addresses(int domain) const;
  /// argv run inside the host's namespace.
  std::vector<std::string> inside(int host, const std::vector<std::string>& argv) const;
  /// Loads a ruleset (host_ruleset) into the host. @throws std::runtime_error with nft's message.
  void apply(int host, const std::string& ruleset);
  /// The host's counters (empty if it has no ruleset).
  std::map<std::string, std::uint64_t> counters(int host) const;
  /// Takes the host's link down (its bridge port) or up again.
  void set_link(int host, bool up);

  /// Prefix of every namespace a lab makes: "wsw-<pid>-".
  static std::string prefix_of(pid_t pid);
  /// Namespaces of labs (any process) that exist now.
  static std::vector<std::string> existing_namespaces();
  /// Removes the namespaces of labs whose process is gone; returns how many.
  static int remove_stale_labs();

 private:
  void remove_all() noexcept;

  int hosts_ = 0;
  std::string bridge_;               // the bridge's namespace
  std::vector<std::string> names_;   // hosts' namespaces
};

}  // namespace wingswarm::analysis
