# rc_gateway against a relay on a pseudo-terminal or a bench relay without a transmitter, with
# the built-in nominal calibration (1000-2000 us over +-0.5 rad). Not for flying.
agent_id: 1
serial:
  port: /dev/ttyUSB0
  baud: 250000
