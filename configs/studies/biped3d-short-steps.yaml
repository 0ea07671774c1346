# The default study (configs/studies/biped3d-exp.yaml: the paper's layout, 78 free entries,
# the touchdown-height H2 stage by BFGS) on the short-step gait (0.32 m steps at 0.6 m/s,
# configs/gaits/biped3d-0.6-short.yaml). The exp target is 0.6, not 0.7: on this gait the exp
# BMI stops at 0.684 with 0.7, and an H2 start above max_rho moves the cap halfway to 1
# (0.84); from 0.509 the H2 stage keeps ρ ≤ 0.65 as the default's does. Touchdown H2
# 462 → 307.6 (the default gait's: 730.8 → 75.07). In the default grid (10 trials,
# results/robustness-biped3d-short-steps) both designs pass 9 of 24 cells at fall rate 0, the
# default study's exp 4 and H2 12: they walk rigid σ 1e-3 and saturation (the default pair
# falls in 3–4 of 10) and lose six of the seven compliant grounds and the +2 mm stairs.
#   bipedctl design exp configs/studies/biped3d-short-steps.yaml --out results/biped3d-short-steps-exp
#   bipedctl design h2 configs/studies/biped3d-short-steps.yaml --from results/biped3d-short-steps-exp \
#       --out results/biped3d-short-steps-h2
name: biped3d-short-steps
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6-short.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6-short.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.6}
output: state
disturbance_channels: ground_height
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
