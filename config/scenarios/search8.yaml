# Eight planes searching the grid, in 0.2 m height steps from 1.6 m to 3.0 m (inside the
# fallback's safe band, 1.5-3.0 m), each with its own seeded sequence of grid points. Fly it:
#   build/release/sim_world/wingswarm-sim --config config/scenarios/search8.yaml
#   wingswarm fly --config config/scenarios/search8.yaml
scenario:
  name: search
  planes: 8
  duration: 120
  altitude: 1.6
  altitude_step: 0.2
