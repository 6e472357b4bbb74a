# rc_gateway of plane 1 in the lab. `wingswarm fly --io lab` passes --port (the simulated
# lab's pty for this plane) and --domain; a real lab sets serial.port to the relay's adapter.
agent_id: 1
dds:
  domain: 0
  transport: default
serial:
  port: /dev/ttyUSB0           # the Pro Mini's USB-serial adapter (real lab)
  baud: 250000
rate: 50.0                   # MSP_SET_RAW_RC frames per second [Hz]
health_rate: 10.0            # [Hz]
failsafe:
  hold_after: 0.100          # [s], as the relay
  failsafe_after: 0.300      # [s], as the relay
  arm_frames: 5
ack_timeout: 0.100           # [s]
ack_loss_failsafe: true
max_command_age: 0.0         # [s]; 0: off
calibration: calibration_1.yaml
