# The 3D biped designed against the height of the ground at touchdown (Problem 2 with d[k]
# the touchdown heights), with the contact guard on the law (controllers/biped3d-guarded.yaml).
# Soft ground sinks the stance foot by millimetres (1.7 mm under the default compliant ground,
# 5 mm at MuJoCo's 20 ms), so every touchdown meets the ground at another height than the
# rigid model's; the shipped designs move the next stride by 0.27 per millimetre.
#   exp: the paper's BMI iteration (Cholesky steps) to ρ < 0.35 (the default study stops at 0.7)
#   h2:  BFGS on the H2 norm from the two touchdown heights to the whole state (output: state),
#        ρ kept ≤ 0.35: the gain from a millimetre of ground to the walk, 153 → 82
#   bipedctl design exp configs/studies/biped3d-touchdown.yaml --out results/biped3d-touchdown-exp
#   bipedctl design h2 configs/studies/biped3d-touchdown.yaml --from results/biped3d-touchdown-exp \
#       --out results/biped3d-touchdown-h2
name: biped3d-touchdown
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-guarded.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.35}
h2: {method: bfgs, max_rho: 0.35, bfgs_iterations: 60}
disturbance_channels: ground_height
output: state
