# 24-inch Edge 540 EPP foam aerobat (Twisted Hobbys), the paper's airframe.
# Sources: "published" = Basescu & Moore (ICRA 2020) / Basescu et al. (Field Robotics 2023);
# "estimated" = an engineering estimate (no public source gives it); "derived" = computed from
# published numbers. Replace estimates with your own measurements (source: measured).
#
# Body frame B: origin at the centre of mass, x forward, y LEFT, z UP (see core/.../frames.hpp).
# The reference geometry table is x forward, y right, z down; it was converted as (x, -y, -z).
name: edge540_24in
description: 24-inch Edge 540 with 5 mocap markers, 2202 2300Kv motor, 7x3.5 prop
frame: FLU
mass: {value: 0.120, source: published}                 # [kg] with markers
inertia: {value: [9.0e-4, 2.2e-3, 3.0e-3], source: estimated}  # [kg m^2] principal, +-50 %
gravity: 9.81                                           # [m/s^2]
air_density: {value: 1.20, source: estimated}           # [kg/m^3] indoor
thrust:                                                 # d(delta_t)/dt = a delta_t + b u_t
  a: {value: -4.9167, source: published}                # [1/s]
  b: {value: 9.6466, source: published}                 # [N/s]; max static thrust -b/a = 1.96 N
propeller:
  disk_area: {value: 0.0248, source: estimated}         # [m^2] 7 in prop
  position: {value: [0.20, 0.0, 0.0], source: estimated}  # [m] hub; thrust along x_B
limits:
  deflection: {value: 0.75, source: estimated}          # [rad] on aileron, elevator, rudder
  surface_rate: {value: 10.0, source: estimated}        # [rad/s]
airframe_box:                                           # oriented box for collision checks [m]
  span: {value: 0.610, source: published}
  length: {value: 0.60, source: estimated}
  height: {value: 0.15, source: estimated}
# The collision shape: boxes inside airframe_box (which bounds them), centre and size in B [m].
# A collision is parts of two planes intersecting; the boxes touching is a near miss (reported
# too). Estimates for the 24-inch Edge 540, each cut generously: the wing at its root chord over
# the whole span, tall enough for the ailerons' full 0.75 rad throw; the profile fuselage with
# fin and rudder at the hull's full height; the 7-inch propeller disk; the tailplane with the
# elevator's throw. Replace with measurements of your airframe.
airframe_parts:
  - {name: wing, centre: [-0.01, 0.0, 0.0], size: [0.24, 0.61, 0.09], source: estimated}
  - {name: fuselage, centre: [0.0, 0.0, 0.0], size: [0.60, 0.05, 0.15], source: estimated}
  - {name: propeller, centre: [0.275, 0.0, 0.0], size: [0.05, 0.18, 0.15], source: estimated}
  - {name: tailplane, centre: [-0.24, 0.0, 0.0], size: [0.12, 0.25, 0.08], source: estimated}
  - {name: fin_and_rudder, centre: [-0.25, 0.0, 0.0], size: [0.10, 0.08, 0.15], source: estimated}
smoothing:
  airspeed: 1.0e-3                                      # [m/s] in |v| = sqrt(|v|^2 + eps^2)
  thrust: 1.0e-4                                        # [N] in the backwash's max(delta_t, 0)

# Flat plates. position: fixed plates give their centroid, actuated ones their hinge, in B [m].
# cp_offset: hinge to centre of pressure in the surface frame [m]. area: geometric [m^2];
# area_factor: the published empirical factor. backwash: gamma (published: 0.1 ailerons and
# rudder, 0.3 elevator, 0 elsewhere). Deflections rotate a surface about its span axis y_S
# (right-hand rule; for horizontal plates y_S = y_B, for vertical plates y_S = -z_B).
surfaces:
  # The wing panels' points are their centres of pressure, placed 5 cm ahead of the centre of
  # mass (the reference table's estimate, 1 cm, is the panels' centroids; a plate's centre of
  # pressure at 10-30 deg incidence lies near 30-40 % of its chord, ahead of the centroid). With
  # 1 cm the airframe needs more than the 0.75 rad elevator limit to trim below 3.5 m/s and cannot
  # trim a 2 m turn at 4 m/s; with 5 cm the neutral point is 2.9 cm behind the centre of mass
  # (about 18 % of the 0.16 m chord), an ordinary static margin. Replace with measured numbers.
  - name: wing_left
    area: {value: 0.032, source: estimated}
    area_factor: {value: 1.7, source: published}
    position: {value: [0.05, 0.15, 0.0], source: estimated}
    orientation: horizontal
  - name: wing_right
    area: {value: 0.032, source: estimated}
    area_factor: {value: 1.7, source: published}
    position: {value: [0.05, -0.15, 0.0], source: estimated}
    orientation: horizontal
  - name: aileron_left
    area: {value: 0.015, source: estimated}
    position: {value: [-0.06, 0.16, 0.0], source: estimated}
    cp_offset: {value: [-0.03, 0.0, 0.0], source: estimated}
    orientation: horizontal
    actuator: aileron_left
    backwash: {value: 0.1, source: published}
  - name: aileron_right
    area: {value: 0.015, source: estimated}
    position: {value: [-0.06, -0.16, 0.0], source: estimated}
    cp_offset: {value: [-0.03, 0.0, 0.0], source: estimated}
    orientation: horizontal
    actuator: aileron_right
    backwash: {value: 0.1, source: published}
  - name: fuselage_horizontal
    area: {value: 0.010, source: estimated}
    area_factor: {value: 1.7, source: published}
    position: {value: [0.0, 0.0, 0.0], source: estimated}
    orientation: horizontal
  - name: fuselage_vertical
    area: {value: 0.038, source: estimated}
    position: {value: [-0.02, 0.0, 0.0], source: estimated}
    orientation: vertical
  - name: stabiliser_horizontal
    area: {value: 0.012, source: estimated}
    position: {value: [-0.30, 0.0, 0.0], source: estimated}
    orientation: horizontal
  - name: elevator
    area: {value: 0.012, source: estimated}
    position: {value: [-0.33, 0.0, 0.0], source: estimated}
    cp_offset: {value: [-0.025, 0.0, 0.0], source: estimated}
    orientation: horizontal
    actuator: elevator
    backwash: {value: 0.3, source: published}
  - name: fin_vertical
    area: {value: 0.006, source: estimated}
    position: {value: [-0.31, 0.0, 0.04], source: estimated}
    orientation: vertical
  - name: rudder
    area: {value: 0.009, source: estimated}
    area_factor: {value: 0.75, source: published}
    position: {value: [-0.34, 0.0, 0.05], source: estimated}
    cp_offset: {value: [-0.03, 0.0, 0.0], source: estimated}
    orientation: vertical
    actuator: rudder
    backwash: {value: 0.1, source: published}
