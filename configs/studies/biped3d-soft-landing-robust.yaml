# The soft-landing study's exp design, then BFGS on the stability radius r of its stride map
# in the state chart (exp.objective: stability_radius): r is the smallest error of A, of any
# structure, that can destabilize the design. From the shipped exp design r grows 0.019 → 0.37
# and the one-stride peak gain falls 57 → 4.6, yet the robustness matrix is no better (see
# results/README.md): the soft-contact stride maps differ from the rigid one by 1.9 (MuJoCo
# 4 ms) to 8.3 (20 ms) in that norm, 5–22× more than r.
name: biped3d-soft-landing-robust
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6-soft-landing.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6-soft-landing.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7, objective: stability_radius, bfgs_iterations: 300}
h2: {w: 0.1, max_iter: 8, method: bfgs, max_rho: 0.75}
