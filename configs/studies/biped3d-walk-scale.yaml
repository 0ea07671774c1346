# The soft-landing study designed at the walk's scale: the rigid stride map's Jacobian at x*
# stacked with its slope over ±0.01 along the section's physical axes (rad, and rad/s over
# √(L/g) = 0.307 s: the size of the matrix's start perturbation), measured by the adaptive
# rigid simulator (one ξ, one margin for both). Start from a stabilizing design, where that
# slope is finite (at ξ⁰ the robot falls from x* ± 0.01). The shipped run starts from the
# soft-landing exp design of commit 468cc93 (ρ 0.689, found when BMI steps still stopped at
# Ipopt's 300-iteration cap; today's study gives ρ 0.516, whose slope is already 0.500):
#   git show 468cc93:results/biped3d-soft-landing-exp/controller.yaml > /tmp/sl-468cc93.yaml
#   bipedctl design exp configs/studies/biped3d-walk-scale.yaml \
#       --controller /tmp/sl-468cc93.yaml --out results/biped3d-walk-scale-exp
# There the slope's ρ is 1.086 while the Jacobian's is 0.689 (the map bends within 0.01 rad):
# the design takes one step, to 0.577 (rigid Jacobian 0.546), and walks near-rigid MuJoCo,
# the 2 cm feet and saturation where that design falls (robustness-biped3d-walk-scale).
name: biped3d-walk-scale
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6-soft-landing.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6-soft-landing.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.6, across_models: true}
# H2 across both models, BFGS with a log barrier on ρ < 0.75 (on the hard cap it reached the
# cap in 3 iterations, then each line search there ran for minutes). Six iterations take H2
# 20.9 → 11.7 (about 4 min); the next ones find no step (the measured model's gradient is the
# rigid one's), so they are not run:
#   bipedctl design h2 configs/studies/biped3d-walk-scale.yaml \
#       --from results/biped3d-walk-scale-exp --out results/biped3d-walk-scale-h2
h2: {w: 0.1, max_iter: 8, method: bfgs, max_rho: 0.75, across_models: true, barrier: 1.0e-3, bfgs_iterations: 6}
design_models:
  - {name: rigid-walk-scale, model: rigid, fd_step: 0.01}
