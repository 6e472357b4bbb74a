#pragma once
// Configuration of the motion-capture gateway (one YAML file; see mocap_gateway/config/).
// Every value has a default and a unit; loading validates each one and names the file, the key
// and the bad value in the error.

#include <cstdint>
#include <string>
#include <vector>

#include "axis_conversion.hpp"
#include "natnet_protocol.hpp"
#include "plane_state_estimator.hpp"
#include "plane_trackers.hpp"
#include "wingswarm/core/yaml_config.hpp"

namespace wingswarm::mocap {

/// Which stream the gateway reads.
enum class SourceKind { kNatNet, kVrpn };

/// NatNet client settings.
struct NatNetSettings {
  std::string server_address = "127.0.0.1";  ///< Motive's IPv4 address; "auto": discover it
  std::uint16_t command_port = 1510;         ///< server command port (UDP)
  std::string local_address = "0.0.0.0";     ///< local interface to bind and join on (0.0.0.0: any)
  bool multicast = true;                     ///< multicast data; false: unicast with keepalive
  std::string multicast_group;               ///< "" : the group announced in SERVERINFO
  std::uint16_t data_port = 0;               ///< multicast data port; 0: the one in SERVERINFO
  double keepalive_interval = 0.25;          ///< unicast KEEPALIVE period [s]
  double reconnect_timeout = 0.5;            ///< silence after which CONNECT is sent again [s]
  /// Where `server_address: auto` broadcasts DISCOVERY (to command_port).
  std::string discovery_address = "255.255.255.255";
  /// NatNet version announced in CONNECT; {0,0,0,0} ("auto"): the server's, once a SERVERINFO
  /// gave it, else 3.0.0.0 as the SDK's NatNetLib 3.0 sends.
  natnet::Version version{};
  double echo_interval = 0.5;                ///< ECHOREQUEST period for the clock [s]; 0: none
  /// Whether the server is found by discovery.
  bool discover() const { return server_address == "auto"; }
};

/// How VRPN header times become swarm-clock stamps.
enum class VrpnStamp {
  kServerClock,    ///< header time + clock_offset (server clock synchronised to the swarm's)
  kReceiptOffset,  ///< header time mapped by the smallest observed receipt delay
};

/// VRPN client settings.
struct VrpnSettings {
  std::string server_address = "127.0.0.1";
  std::uint16_t port = 3883;                 ///< server TCP port
  double connect_timeout = 1.0;              ///< one connection attempt [s]
  double reconnect_interval = 0.2;           ///< wait between attempts [s]
  double idle_timeout = 2.0;                 ///< no bytes for this long: reconnect [s]
  VrpnStamp stamp = VrpnStamp::kServerClock;
  double clock_offset = 0.0;                 ///< added to header times (kServerClock) [s]
};

/// DDS side.
struct DdsSettings {
  int domain_id = 0;
  std::string qos_file;        ///< "" : the project's profiles
  bool udp_only = false;       ///< UDPv4 only (across namespaces and containers)
  std::string participant_name = "mocap_gateway";
  std::string secure_dir;  ///< DDS Security folder (--secure, not in the YAML file); "": off
  std::string identity;    ///< its identity; "": mocap_gateway
};

/// Axis convention of the stream and its placement in the world frame.
struct AxesSettings {
  UpAxis up = UpAxis::kY;                       ///< Motive default: Y up
  double world_yaw = 0.0;                       ///< heading of the stream's x axis in W [rad]
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< stream origin in W [m]
  AxisConversion conversion() const { return AxisConversion(up, world_yaw, origin); }
};

/// The whole gateway.
struct GatewayConfig {
  SourceKind source = SourceKind::kNatNet;
  NatNetSettings natnet;
  VrpnSettings vrpn;
  AxesSettings axes;
  double frame_rate = 100.0;       ///< nominal stream rate [Hz]
  double silence_periods = 1.5;    ///< a plane silent this many frame periods is invalid
  EstimatorSettings estimator;
  DdsSettings dds;
  std::vector<PlaneBinding> planes;

  /// Silence after which a plane's state is marked invalid [s].
  double silence_timeout() const { return silence_periods / frame_rate; }
};

/// Reads and validates a gateway config. @throws core::ConfigError naming file, key and value.
GatewayConfig load_gateway_config(const core::ConfigNode& root);

}  // namespace wingswarm::mocap
