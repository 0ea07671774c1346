# biped3d-margins.yaml with d[k] every state component after both impacts of a stride
# (disturbance_channels: impact_states): an impact model's error, positions included, as soft
# ground makes it, not only the post-impact velocities. The same start and commands:
#   bipedctl design h2 configs/studies/biped3d-margins-impact.yaml \
#     --from results/biped3d-h2-rate-schedule --out results/biped3d-margins-impact-h2
name: biped3d-margins-impact
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-rate-schedule.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
disturbance_channels: impact_states
output: contact_margins
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
