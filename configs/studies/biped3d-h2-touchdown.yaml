# The default study's H2 stage in sessions 27–34 (results/biped3d-h2-touchdown): Problem 2
# with d[k] the touchdown heights and the whole state as output, on the paper's law, from the
# default exp design. The chains of sessions 31–34 start from it (biped3d-h2-rate-schedule,
# the margin studies). Its exp section is the default study's.
# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.6491 in 7 iterations, every BMI step solved (exp.step_iterations 3000; at Ipopt's
# former cap of 300 the first steps stopped unsolved and the path depended on rounding: 0.668
# in 6 or 0.61, by machine and BLAS threads, issue 15); w = 1 reached 0.529 in 6.
# With up to 30 iterations (configs/paper.yaml, results/paper) the paper's weights reach
# 0.6925 (w = 0.05, 13 iterations), 0.5912 (0.1, 14) and 0.5158 (0.5, 13).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-h2-touchdown
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
# H2: Problem 2 with d[k] the ground's height at the two touchdowns of a stride and the whole
# state as the output (the touchdown study's H2 stage, studies/biped3d-touchdown.yaml, on the
# paper's law), by BFGS with ρ kept ≤ 0.65: 730.8 → 75.1 from the exp design. Soft ground sinks
# the stance foot by millimetres, so every touchdown meets another height than the rigid
# model's. The paper's own H2 problem (post-impact velocities to the COM velocity,
# studies/biped3d-h2-paper.yaml: 8.012 → 4.696 at ρ 0.609 by the BMI) moves ξ to where the exp
# design's MuJoCo walks fall. In the default matrix (results/robustness-biped3d, 10 trials)
# this H2 design walks 12 of the 24 cells at fall rate 0, among them every compliant ground but
# k = 1e6, where the exp design walks 4 and the paper-H2 design none.
output: state
disturbance_channels: ground_height
h2: {method: bfgs, max_rho: 0.65, bfgs_iterations: 60}
