#include "netlab.hpp"

#include <arpa/inet.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "child_process.hpp"

namespace wingswarm::analysis {
namespace {

constexpr const char* kTable = "wingswarm_loss";
constexpr const char* kSubnet = "10.77.0.";

std::string address_set(const std::vector<std::string>& addresses) {
  std::string s = "{ ";
  for (std::size_t i = 0; i < addresses.size(); ++i) {
    if (i > 0) s += ", ";
    s += addresses[i];
  }
  return s + " }";
}

// One traffic class in one direction: a counting rule, then the dropping one.
void add_loss(std::ostringstream& o, const std::string& match, double loss,
              const std::string& name) {
  const long threshold = std::lround(loss * 10000.0);
  o << "    " << match << " counter comment \"" << name << "_seen\"\n";
  o << "    " << match << " numgen random mod 10000 < " << threshold << " counter drop comment \""
    << name << "_dropped\"\n";
}

std::string host_name(int host) {
  std::string name = host == 0 ? "world" : "a";
  if (host > 0) name += std::to_string(host);
  return name;
}
std::string port_name(int host) {  // the host's link's end on the bridge
  std::string name = "p";
  name += std::to_string(host);
  return name;
}

// Kills whatever still runs in a namespace (a flight's processes outliving a killed launcher),
// then removes the namespace's name (and with it, once empty, the namespace).
void delete_namespace(const std::string& ns) {
  std::istringstream pids(run_capture({"ip", "netns", "pids", ns}));
  for (std::string pid; pids >> pid;) kill(static_cast<pid_t>(std::stol(pid)), SIGKILL);
  run_capture({"ip", "netns", "delete", ns});
}

}  // namespace

std::string host_ruleset(const agent::NetworkSettings& network, const HostAddresses& addresses,
                         int agent, bool block_multicast) {
  check_ipv4(addresses.world);
  for (const std::string& a : addresses.agents) check_ipv4(a);
  std::ostringstream in, out;
  if (agent > 0 && network.loss_on(agent)) {
    // DDS user data of this domain: odd ports from 7400 + 250 d + 11.
    const int base = 7400 + 250 * addresses.domain;
    char ports[64];
    std::snprintf(ports, sizeof ports, "udp dport %d-%d udp dport & 1 == 1", base + 11, base + 249);
    std::vector<std::string> peers;
    for (std::size_t i = 0; i < addresses.agents.size(); ++i) {
      if (static_cast<int>(i) + 1 != agent) peers.push_back(addresses.agents[i]);
    }
    const bool plan_in = network.loss_direction != "out", plan_out = network.loss_direction != "in";
    if (network.loss_plan > 0.0 && !peers.empty()) {
      if (plan_in) add_loss(in, "ip saddr " + address_set(peers) + " " + ports, network.loss_plan, "plan_in");
      if (plan_out) add_loss(out, "ip daddr " + address_set(peers) + " " + ports, network.loss_plan, "plan_out");
    }
    if (network.loss_state > 0.0) {
      add_loss(in, "ip saddr " + addresses.world + " " + ports, network.loss_state, "state_in");
    }
    if (network.loss_command > 0.0) {
      add_loss(out, "ip daddr " + addresses.world + " " + ports, network.loss_command, "command_out");
    }
  }
  if (block_multicast) {
    out << "    ip daddr 224.0.0.0/4 counter drop comment \"multicast_out_dropped\"\n";
  }
  if (in.str().empty() && out.str().empty()) return "";
  std::ostringstream o;
  o << "table inet " << kTable << " {\n";
  if (!in.str().empty()) {
    o << "  chain input {\n    type filter hook input priority filter; policy accept;\n"
      << in.str() << "  }\n";
  }
  if (!out.str().empty()) {
    o << "  chain output {\n    type filter hook output priority filter; policy accept;\n"
      << out.str() << "  }\n";
  }
  o << "}\n";
  return o.str();
}

void check_ipv4(const std::string& address) {
  in_addr parsed{};
  if (inet_pton(AF_INET, address.c_str(), &parsed) != 1) {
    throw std::invalid_argument("'" + address + "' is not an IPv4 address");
  }
}

std::map<std::string, std::uint64_t> parse_rule_counters(const std::string& listing) {
  std::map<std::string, std::uint64_t> counters;
  static const std::regex rule(R"re(counter packets (\d+) bytes \d+.*comment "([A-Za-z0-9_]+)")re");
  std::istringstream lines(listing);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (std::regex_search(line, m, rule)) counters[m[2].str()] = std::stoull(m[1].str());
  }
  return counters;
}

std::string NetLab::prefix_of(pid_t pid) { return "wsw-" + std::to_string(pid) + "-"; }

std::vector<std::string> NetLab::existing_namespaces() {
  std::vector<std::string> out;
  std::istringstream lines(run_capture({"ip", "netns", "list"}));
  for (std::string line; std::getline(lines, line);) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind("wsw-", 0) == 0) out.push_back(name);
  }
  return out;
}

int NetLab::remove_stale_labs() {
  int removed = 0;
  for (const std::string& name : existing_namespaces()) {
    const pid_t pid = static_cast<pid_t>(std::atol(name.c_str() + 4));
    if (pid > 0 && (kill(pid, 0) == 0 || errno == EPERM)) continue;  // its lab is alive
    try {
      delete_namespace(name);
      ++removed;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "netlab: cannot remove stale namespace %s: %s\n", name.c_str(), e.what());
    }
  }
  return removed;
}

NetLab::NetLab(int agents, bool multicast) : hosts_(agents + 1) {
  if (geteuid() != 0) {
    throw std::runtime_error("network namespaces need root (ip netns); run as root or with sudo");
  }
  if (agents < 1 || agents > 200) throw std::invalid_argument("netlab: 1 to 200 agents");
  remove_stale_labs();
  const std::string prefix = prefix_of(getpid());
  bridge_ = prefix + "br";
  for (int h = 0; h < hosts_; ++h) names_.push_back(prefix + host_name(h));
  try {
    run_capture({"ip", "netns", "add", bridge_});
    run_capture({"ip", "-n", bridge_, "link", "add", "br0", "type", "bridge"});
    // Flood multicast to every port: no IGMP querier runs here to teach snooping.
    run_capture({"ip", "-n", bridge_, "link", "set", "br0", "type", "bridge", "mcast_snooping", "0"});
    run_capture({"ip", "-n", bridge_, "link", "set", "br0", "up"});
    for (int h = 0; h < hosts_; ++h) {
      const std::string& ns = names_[static_cast<std::size_t>(h)];
      const std::string port = port_name(h);
      run_capture({"ip", "netns", "add", ns});
      run_capture({"ip", "link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", port,
                   "netns", bridge_});
      run_capture({"ip", "-n", bridge_, "link", "set", port, "master", "br0"});
      run_capture({"ip", "-n", bridge_, "link", "set", port, "up"});
      run_capture({"ip", "-n", ns, "link", "set", "lo", "up"});
      run_capture({"ip", "-n", ns, "addr", "add", address(h) + "/24", "dev", "eth0"});
      run_capture({"ip", "-n", ns, "link", "set", "eth0", "up"});
      if (multicast) {
        run_capture({"ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0"});
      }
    }
  } catch (...) {
    remove_all();
    throw;
  }
}

NetLab::~NetLab() { remove_all(); }

void NetLab::remove_all() noexcept {
  // A namespace takes its end of every veth with it (and so the pair), the bridge's namespace
  // the bridge; nftables tables live in the hosts' namespaces.
  std::vector<std::string> all = names_;
  all.push_back(bridge_);
  for (const std::string& ns : all) {
    if (ns.empty()) continue;
    try {
      delete_namespace(ns);
    } catch (const std::exception& e) {
      if (std::string(e.what()).find("No such file") == std::string::npos) {
        std::fprintf(stderr, "netlab: %s\n", e.what());
      }
    }
  }
  names_.clear();
  bridge_.clear();
}

std::string NetLab::address(int host) const { return kSubnet + std::to_string(host + 1); }

HostAddresses NetLab::addresses(int domain) const {
  HostAddresses a;
  a.world = address(0);
  for (int h = 1; h < hosts_; ++h) a.agents.push_back(address(h));
  a.domain = domain;
  return a;
}

std::vector<std::string> NetLab::inside(int host, const std::vector<std::string>& argv) const {
  std::vector<std::string> out = {"ip", "netns", "exec", ns(host)};
  out.insert(out.end(), argv.begin(), argv.end());
  return out;
}

void NetLab::apply(int host, const std::string& ruleset) {
  if (ruleset.empty()) return;
  const std::string file = "/tmp/" + ns(host) + ".nft";
  FILE* f = std::fopen(file.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + file);
  std::fputs(ruleset.c_str(), f);
  std::fclose(f);
  try {
    run_capture(inside(host, {"nft", "-f", file}));
  } catch (...) {
    std::remove(file.c_str());
    throw;
  }
  std::remove(file.c_str());
}

std::map<std::string, std::uint64_t> NetLab::counters(int host) const {
  try {
    return parse_rule_counters(run_capture(inside(host, {"nft", "list", "table", "inet", kTable})));
  } catch (const std::exception&) {
    return {};  // no ruleset on this host
  }
}

void NetLab::set_link(int host, bool up) {
  run_capture({"ip", "-n", bridge_, "link", "set", port_name(host), up ? "up" : "down"});
}

}  // namespace wingswarm::analysis
