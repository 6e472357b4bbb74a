# wingswarm-mocap for the lab (the simulated one: wingswarm-world --io lab). For a real lab, set
# server_address and local_address to the Motive PC's and this machine's addresses on the mocap
# network and multicast as Motive streams; everything else is what a real lab uses.
source: natnet

natnet:
  server_address: 127.0.0.1   # the Motive PC (the simulated lab: this machine)
  command_port: 1510          # lab.yaml's natnet.command_port
  local_address: 127.0.0.1    # this machine's address on the mocap network
  multicast: false            # unicast: frames to our command socket, kept alive with KEEPALIVE
  keepalive_interval: 0.25    # [s]
  reconnect_timeout: 0.5      # no frames for this long: CONNECT again [s]
  version: auto               # the server's
  echo_interval: 0.5          # ECHOREQUEST period: the server clock's offset and drift [s]

axes:
  up: y                       # Motive's default
  world_yaw: 0.0              # [rad]
  origin: [0, 0, 0]           # [m]

frame_rate: 100               # Motive's frame rate = the scenario's world.mocap_rate [Hz]
silence_periods: 3.0         # a plane silent this many frame periods is published invalid (the
                              # simulated Motive shares 2 loaded cores: its frames come late)

estimator:
  max_speed: 30.0
  max_rate: 30.0
  max_frame_gap: 0.1
  velocity_cutoff: 0.0        # raw differences, as the paper

dds:
  domain_id: 0                # `wingswarm fly` passes --domain

planes:                       # rigid bodies named in Motive PlaneN, streaming id N
  - {agent_id: 1, rigid_body: Plane1}
  - {agent_id: 2, rigid_body: Plane2}
  - {agent_id: 3, rigid_body: Plane3}
