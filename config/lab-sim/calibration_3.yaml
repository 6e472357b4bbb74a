# Plane 3's channels (see calibration_1.yaml). Its aileron servo is reversed, its elevator not.
channels:
  - function: throttle
    points: [{value: 0.0, pulse: 1120}, {value: 1.0, pulse: 1880}]
  - function: aileron
    points: [{value: -0.75, pulse: 1945}, {value: 0.0, pulse: 1500}, {value: 0.75, pulse: 1055}]
  - function: elevator
    points: [{value: -0.75, pulse: 1060}, {value: 0.0, pulse: 1490}, {value: 0.75, pulse: 1935}]
    failsafe: -0.05
  - function: rudder
    points: [{value: -0.75, pulse: 1075}, {value: 0.75, pulse: 1925}]
  - function: arm
