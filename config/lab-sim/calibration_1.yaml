# Plane 1's channels (Spektrum order, then the relay's arm channel). Measured end points and
# neutral, value -> pulse; deflections [rad] (aileron: the right aileron), throttle [0, 1].
# The throws cover the aircraft's 0.75 rad limit. The elevator servo is reversed.
# In the simulated lab the relay inverts exactly these points; for a real plane rewrite them with
# `rc_calibrate record`.
channels:
  - function: throttle
    points: [{value: 0.0, pulse: 1100}, {value: 1.0, pulse: 1900}]
  - function: aileron
    points: [{value: -0.75, pulse: 1050}, {value: 0.0, pulse: 1502}, {value: 0.75, pulse: 1950}]
  - function: elevator
    points: [{value: -0.75, pulse: 1940}, {value: 0.0, pulse: 1496}, {value: 0.75, pulse: 1060}]
    failsafe: -0.05          # glide trim [rad]
  - function: rudder
    points: [{value: -0.75, pulse: 1080}, {value: 0.75, pulse: 1920}]
  - function: arm
