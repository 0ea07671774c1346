# H2 design robust to other contact models (issue "Robust beyond the rigid model"): besides
# the impact-velocity channels of Problem 2, every MuJoCo design model's touchdown mismatch
# (one stride from x*, MuJoCo against the rigid map, in the balanced chart) is a disturbance
# channel, weighted by h2.mismatch_weight and re-measured before each round. Whole state as
# the H2 output (as biped3d-h2-state). Start: `--from` the default exp design.
name: biped3d-h2-matched
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
output: state
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8, step: cholesky, matched_channels: true, mismatch_weight: 10.0, rounds: 2}
design_models:
  - {name: mujoco-1ms, model: mujoco, contact: {time_constant: 0.001}}
  - {name: mujoco-4ms, model: mujoco, contact: {time_constant: 0.004}}
  - {name: mujoco-20ms, model: mujoco, contact: {time_constant: 0.02}}
