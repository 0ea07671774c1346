# The default 3D study (biped3d-exp.yaml) with the contact guard on the law
# (controllers/biped3d-guarded.yaml). The guard is inactive along the orbit, so the exp and
# H2 designs are the default study's (the same ρ, H2 and ξ); only walks away from the orbit
# differ, where it keeps the stance foot's ground reaction inside the friction cone and above
# 10% of the weight (results/README.md: the robustness matrix with and without it).
name: biped3d-guarded
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-guarded.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
# the touchdown H2 stage (studies/biped3d-h2-touchdown.yaml: ground heights at touchdown to the whole state, BFGS, ρ ≤ 0.65)
output: state
disturbance_channels: ground_height
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
