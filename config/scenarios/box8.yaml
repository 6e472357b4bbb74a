# Eight planes on the box, alternating directions (odd planes clockwise), in 0.2 m height steps
# from 1.6 m to 3.0 m: the fallback's safe band (controller.safe_z_min/max, 1.5-3.0 m) holds all
# eight patterns, and a plane dropped to its fallback returns to its own lane. Launch points:
# agent/src/swarm_config.cpp, box_launch_arcs. Fly it:
#   build/release/sim_world/wingswarm-sim --config config/scenarios/box8.yaml
#   wingswarm fly --config config/scenarios/box8.yaml
scenario:
  name: box
  planes: 8
  duration: 120
  altitude: 1.6
  altitude_step: 0.2
