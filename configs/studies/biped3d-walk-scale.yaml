# The soft-landing study designed at the walk's scale: the rigid stride map's Jacobian at x*
# and its slope over ±0.03 (balanced chart of S; the size of the walk's disturbances),
# measured by the adaptive rigid simulator, stacked (one ξ, one margin). Start from the
# soft-landing exp design, where the slope is finite (at ξ⁰ the robot falls from x* ± 0.03):
#   bipedctl design exp configs/studies/biped3d-soft-landing.yaml --out results/biped3d-soft-landing-exp
#   bipedctl design exp configs/studies/biped3d-walk-scale.yaml \
#       --controller results/biped3d-soft-landing-exp/controller.yaml --out results/biped3d-walk-scale-exp
# The slope there is 0.771 at ρ 0.689 (the map bends most along the stance leg's pitch
# rates); the design ends at 0.485 / 0.382 in 2 steps and walks 7 of the 13 quick-grid cells
# at fall rate 0 against the soft-landing design's 3 (results/robustness-biped3d-walk-scale).
name: biped3d-walk-scale
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6-soft-landing.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6-soft-landing.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.6, across_models: true}
h2: {w: 0.1, max_iter: 8, method: bfgs, max_rho: 0.75, across_models: true}
design_models:
  - {name: rigid-walk-scale, model: rigid, fd_step: 0.01}
