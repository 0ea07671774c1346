# The default 3D study (biped3d-exp.yaml) with the rate-gain schedule on the law
# (controllers/biped3d-rate-schedule.yaml: K_v from 0.1 of itself at each impact back to all
# of it at 30% of the phase). The same two stages: the paper's exp BMI to ρ < 0.7, then the
# H2 norm from the touchdown heights to the whole state by BFGS at ρ ≤ 0.65.
name: biped3d-rate-schedule
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-rate-schedule.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
output: state
disturbance_channels: ground_height
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
