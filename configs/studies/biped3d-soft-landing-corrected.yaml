# The default 3D study on the soft-landing gait (configs/gaits/biped3d-0.6-soft-landing.yaml):
# the paper's controller layout (78 free entries) and design settings. Its exp design walks
# the MuJoCo cells at 1 and 4 ms contact of the robustness matrix, where the paper's gait's
# designs fall (results/robustness-biped3d-soft-landing). H2: `design h2 --method bfgs`.
name: biped3d-soft-landing-corrected
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6-soft-landing.yaml
controller: ../controllers/biped3d-corrected.yaml
orbit: ../orbits/biped3d-0.6-soft-landing.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8, method: bfgs, max_rho: 0.75}
