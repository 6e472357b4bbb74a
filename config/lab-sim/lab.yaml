# The simulated lab (wingswarm-world --io lab; docs/lab-sim.md): what the world plays at the lab's
# own interfaces. The world is Motive (NatNet on natnet.command_port) and, per plane, the PPM
# relay at the far end of that plane's serial line: a pty the world links at OUT/ptys/planeN
# (or --pty-dir DIR), which `wingswarm fly --io lab` gives that plane's rc_gateway as --port.
# For a real lab this file is not used: Motive and the relays are the real ones.
natnet:
  address: 127.0.0.1        # where the server's command socket binds (the "Motive PC")
  command_port: 1510        # Motive's command port; mocap.yaml's natnet.command_port
  multicast: false          # unicast to every client that sent CONNECT (mocap.yaml: multicast false)
  multicast_group: 239.255.42.99   # multicast: the group and port announced in SERVERINFO
  data_port: 1511
  version: "4.1"            # NatNet frame layout streamed (3.0 to 4.x)
  clock_frequency: 10000000 # the server clock's ticks per second (mid-exposure, transmit, echo)
launch_hold: 1.0            # until its relay first arms, a plane flies its throw for at most this [s]
prelaunch: 2.0              # the planes sit still, streamed, this long after every agent is ready [s]
relays:                     # one per plane: its rc_gateway file, whose calibration the relay inverts
  - {plane: 1, rc_gateway: rc_gateway_1.yaml}
  - {plane: 2, rc_gateway: rc_gateway_2.yaml}
  - {plane: 3, rc_gateway: rc_gateway_3.yaml}
