name: biped3d-exp
robot: /work/main/configs/robots/biped3d.yaml
gait: /work/main/results/batch-biped3d-landing-acceleration/h2-landing_acceleration100/inputs/gait.yaml
controller: /work/main/configs/controllers/biped3d.yaml
orbit: /work/main/configs/orbits/biped3d-0.6.npz
exp:
  w: 5.0
  max_iter: 20
  target_rho: 0.7
output: state
disturbance_channels: ground_height
h2:
  method: bfgs
  max_rho: 0.65
  bfgs_iterations: 60
