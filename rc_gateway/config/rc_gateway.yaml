# rc_gateway for one plane: its commands from DDS to the PPM relay over USB serial.
agent_id: 1                  # the plane whose command topic samples are forwarded
dds:
  domain: 0                  # one DDS domain per swarm
  transport: default         # default (UDP + shared memory) | udp (UDPv4 only)
serial:
  port: /dev/ttyUSB0         # the Pro Mini's USB-serial adapter
  baud: 250000               # exact on the 8 MHz ATmega328P (also 100000, 76800, 38400) [baud]
rate: 50.0                   # MSP_SET_RAW_RC frames per second [Hz]
health_rate: 10.0            # rc_link_health samples per second [Hz]
failsafe:
  hold_after: 0.100          # no fresh command for this long: hold the last channels [s]
  failsafe_after: 0.300      # ... for this long: throttle off, surfaces to failsafe values [s]
  arm_frames: 5              # consecutive fresh armed commands after a disarm to (re-)arm
ack_timeout: 0.100           # a frame not acknowledged within this counts as lost [s]
ack_loss_failsafe: true      # no acknowledgement for failsafe_after while armed: failsafe
max_command_age: 0.0         # reject commands stamped further than this from the wall clock [s]; 0: off
calibration: calibration_example.yaml   # relative to this file
