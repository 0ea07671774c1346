# biped3d-margins-impact.yaml with a second H2 term (h2_terms): the whole state under the
# touchdown heights, the default study's objective, at weight 0.5. The margin term alone lets
# the walk's shift on stairs grow: the DC gain (I − A)⁻¹B per metre of touchdown height is 55
# for the schedule design and 269 for the impact-state margin design (section state units),
# whose +2 mm stairs leave the friction cone at steps 21–22. At weight 0.5 the margin term
# ends where it ends alone (112.9 against 113.7), the touchdown term at 170.3 (685.1 alone),
# ρ 0.482. At weight 1.0 the margin term stalls at 144.9 and rigid σ 1e-2 falls (screen in
# results/README.md, session 34). Same start:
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
  - {disturbance_channels: ground_height, output: state, weight: 0.5}
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
