# Channel calibration of one plane: per channel, measured points value -> pulse width.
# value: deflection [rad] (aileron = right-aileron deflection) or throttle [0, 1]; pulse [us].
# Two points (the measured end points) or three (end points and neutral); commands beyond the
# measured throws are clamped to the end points, every pulse to [safe_min, safe_max].
# failsafe: value sent in failsafe and while disarmed (throttle must be 0; surfaces neutral or
# glide trim). The list order is the channel order on the wire and in the PPM frame (Spektrum:
# throttle, aileron, elevator, rudder, gear). Rewrite with `rc_calibrate record`.
# These numbers are an example, not a measured airframe.
channels:
  - function: throttle
    points: [{value: 0.0, pulse: 1100}, {value: 1.0, pulse: 1900}]
    safe_min: 1000
    safe_max: 2000
  - function: aileron
    points: [{value: -0.52, pulse: 1020}, {value: 0.0, pulse: 1505}, {value: 0.55, pulse: 1990}]
    failsafe: 0.0
  - function: elevator
    points: [{value: -0.61, pulse: 1960}, {value: 0.0, pulse: 1490}, {value: 0.58, pulse: 1030}]
    failsafe: -0.05          # glide trim [rad]
  - function: rudder
    points: [{value: -0.70, pulse: 1000}, {value: 0.70, pulse: 2000}]
    failsafe: 0.0
  - function: arm            # the relay's arm channel (kArmChannel = 4 in relay_config.h)
