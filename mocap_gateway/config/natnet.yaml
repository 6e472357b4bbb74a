# wingswarm-mocap reading OptiTrack Motive's native NatNet stream (Motive: Edit > Settings >
# Streaming: enable NatNet, transmission type multicast or unicast, Up Axis Y or Z).
# Units: SI (m, s, rad, Hz). Every key is optional except source and planes.
source: natnet

natnet:
  server_address: 192.168.1.10   # the Motive PC; auto: find it by DISCOVERY broadcast (below)
  discovery_address: 255.255.255.255   # where auto broadcasts (or the subnet's, 192.168.1.255)
  command_port: 1510             # Motive's command port (UDP)
  local_address: 192.168.1.20    # this machine's address on the mocap network
  multicast: true                # false: unicast (frames come to the command socket),
                                 # kept alive with KEEPALIVE
  multicast_group: ""            # "": the group Motive announces in SERVERINFO (239.255.42.99)
  data_port: 0                   # 0: the data port Motive announces (1511)
  keepalive_interval: 0.25       # unicast keepalive period [s]
  reconnect_timeout: 0.5         # no frames for this long: send CONNECT again [s]
  version: auto                  # NatNet version announced in CONNECT: auto (the server's, once
                                 # known, else 3.0 as the SDK's NatNetLib 3.0) or e.g. 3.0, 4.1
  echo_interval: 0.5             # ECHOREQUEST period: the server's clock offset and drift [s];
                                 # 0: none (stamps from receipt times alone)

axes:
  up: y                # the stream's up axis: y (Motive's default) or z
  world_yaw: 0.0       # heading of the stream's x axis in the world frame (z up) [rad]
  origin: [0, 0, 0]    # the stream's origin in the world frame [m]

frame_rate: 100        # Motive's frame rate [Hz]
silence_periods: 1.5   # a plane silent for this many frame periods is published as invalid

estimator:
  max_speed: 30.0       # faster pose jumps are rejected as identity swaps [m/s]
  max_rate: 30.0        # faster attitude jumps are rejected [rad/s]
  jump_margin: 0.05     # allowance on top of max_speed * dt [m]
  angle_margin: 0.1     # allowance on top of max_rate * dt [rad]
  max_rejections: 10    # after this many consecutive rejections the new pose is accepted
  max_frame_gap: 0.1    # a longer gap between frames restarts differentiation [s]
  velocity_cutoff: 0.0  # first-order low-pass on velocities [Hz]; 0: raw differences (paper)

dds:
  domain_id: 0
  udp_only: false       # true across network namespaces or containers
  # qos_file: /path/to/profiles.xml   (default: the project's idl/qos/wingswarm_profiles.xml)

planes:
  # Each plane's rigid body, by its Motive name (resolved through MODELDEF) or streaming id.
  - agent_id: 1
    rigid_body: Plane1
  - agent_id: 2
    rigid_body_id: 2
    # Rigid body not defined nose along Motive's x axis: extra rotation of the body frame
    # (roll, pitch, yaw) [rad].
    body_rpy_offset: [0.0, 0.0, 0.0]
