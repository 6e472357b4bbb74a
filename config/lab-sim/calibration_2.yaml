# Plane 2's channels (see calibration_1.yaml). Its elevator and rudder servos are reversed.
channels:
  - function: throttle
    points: [{value: 0.0, pulse: 1080}, {value: 1.0, pulse: 1920}]
  - function: aileron
    points: [{value: -0.75, pulse: 1060}, {value: 0.0, pulse: 1498}, {value: 0.75, pulse: 1940}]
  - function: elevator
    points: [{value: -0.75, pulse: 1950}, {value: 0.0, pulse: 1505}, {value: 0.75, pulse: 1050}]
    failsafe: -0.05
  - function: rudder
    points: [{value: -0.75, pulse: 1910}, {value: 0.75, pulse: 1090}]
  - function: arm
