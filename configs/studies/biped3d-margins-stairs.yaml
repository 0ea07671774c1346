# biped3d-margins-impact.yaml with a second H2 term: the whole state under the touchdown
# heights (the default study's objective). The margin term alone lets the walk's shift on
# stairs grow 5× (DC gain (I − A)⁻¹B per metre of touchdown height: 55 → 269 in the
# section state's units), and the impact-state margin design leaves the +2 mm stairs' friction
# cone at steps 21–22, where the schedule design walks them. Same start and commands:
#   bipedctl design h2 configs/studies/biped3d-margins-stairs.yaml \
#     --from results/biped3d-h2-rate-schedule --out results/biped3d-margins-stairs-h2
name: biped3d-margins-stairs
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-rate-schedule.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
disturbance_channels: impact_states
output: contact_margins
h2_terms:
  - {disturbance_channels: ground_height, output: state, weight: 1.0}
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
