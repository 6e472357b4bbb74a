# wingswarm-mocap reading Motive's VRPN server (what the paper used): TCP only, port 3883.
# Units: SI (m, s, rad, Hz). Every key is optional except source and planes.
source: vrpn

vrpn:
  server_address: 192.168.1.10   # the Motive PC
  port: 3883
  connect_timeout: 1.0           # one connection attempt [s]
  reconnect_interval: 0.2        # wait between attempts [s]
  idle_timeout: 2.0              # no bytes for this long: reconnect [s]
  stamp: server_clock            # header time is on the swarm clock (chrony on the Motive PC);
                                 # receipt_offset: map it by the smallest receipt delay seen
  clock_offset: 0.0              # added to header times with server_clock [s]

axes:
  up: y                # Motive's VRPN stream follows its Up Axis setting (default y)
  world_yaw: 0.0       # [rad]
  origin: [0, 0, 0]    # [m]

frame_rate: 100        # [Hz]
silence_periods: 1.5   # VRPN sends nothing for a lost body: this silence marks it lost

estimator:
  max_speed: 30.0
  max_rate: 30.0
  velocity_cutoff: 0.0

dds:
  domain_id: 0

planes:
  # The tracker device "Plane1@192.168.1.10" is the sender "Plane1"; either spelling works.
  - agent_id: 1
    rigid_body: Plane1@192.168.1.10
  - agent_id: 2
    rigid_body: Plane2
    sensor: 0
