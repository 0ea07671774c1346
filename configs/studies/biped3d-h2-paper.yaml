# The default 3D study with the paper's H2 problem (Problem 2 as in Section VII): d[k] the
# post-impact velocities, the COM velocity as the output, the BMI iteration of H2 steps
# (32)-(36). From the default exp design (results/biped3d-exp): 8.012 → 4.696 (−41%) at
# ρ 0.609, every step solved. That design walks no cell of the robustness matrix at fall
# rate 0 (10 trials; it falls in MuJoCo at 1 and 4 ms, where the exp design walks), so the
# default study's H2 stage was the touchdown-height problem instead in sessions 27–34
# (studies/biped3d-h2-touchdown.yaml, 12 cells; the matrix side by side: results/robustness-biped3d).
#   bipedctl design h2 configs/studies/biped3d-h2-paper.yaml --from results/biped3d-exp \
#       --out results/biped3d-h2-regularized
name: biped3d-h2-paper
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8, step: cholesky}
