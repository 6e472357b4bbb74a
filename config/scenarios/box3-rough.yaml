# The 3-plane box in rough air: 10 % model error, 0.3 m/s gusts, mocap noise 2 mm and 0.01 rad.
# The tubes the planes measure grow (controller.tube_*), and peers keep the growth as margin.
# Fly it (box4-rough.yaml has four planes):
#   build/release/sim_world/wingswarm-sim --config config/scenarios/box3-rough.yaml
scenario:
  name: box
  planes: 3
  duration: 120
world:
  model_error: 0.1
  gust_sigma: 0.3
  position_noise: 0.002
  attitude_noise: 0.01
