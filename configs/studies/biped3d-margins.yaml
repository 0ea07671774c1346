# The contact-margin H2 design on the rate-gain schedule's law (results/README.md, session 33).
# Problem 2 with d[k] the post-impact velocities of the L→R impact and the output c the
# within-step contact margins' relative use δm/m (friction cone and normal force at every 8th
# node of both stance phases, bipedctl/poincare/margins.py: margin_output, its rows taken at
# the starting ξ), by BFGS at ρ ≤ 0.65. It starts from the touchdown H2 design (the default
# study's H2 stage in sessions 27–34) with the schedule added (g₀ 0.1 over 30% of each phase):
#   bipedctl design law configs/studies/biped3d-h2-touchdown.yaml --from results/biped3d-h2-touchdown \
#     --rate-gain-start 0.1 --rate-gain-fraction 0.3 --out results/biped3d-h2-rate-schedule
#   bipedctl design h2 configs/studies/biped3d-margins.yaml --from results/biped3d-h2-rate-schedule \
#     --out results/biped3d-margins-h2
# The first-order impact-velocity tolerance (bipedctl analyze: the d[k] std at which the worst
# margin's spread equals the margin) goes 0.0037 (touchdown H2) → 0.0084 (with the schedule) →
# 0.097 rad/s here.
name: biped3d-margins
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-rate-schedule.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
disturbance_channels: velocities
output: contact_margins
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
