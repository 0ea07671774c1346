# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.6491 in 7 iterations, every BMI step solved (exp.step_iterations 3000; at Ipopt's
# former cap of 300 the first steps stopped unsolved and the path depended on rounding: 0.668
# in 6 or 0.61, by machine and BLAS threads, issue 15); w = 1 reached 0.529 in 6.
# With up to 30 iterations (configs/paper.yaml, results/paper) the paper's weights reach
# 0.6925 (w = 0.05, 13 iterations), 0.5912 (0.1, 14) and 0.5158 (0.5, 13).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
# H2: the paper's BMI iteration (8.012 → 5.318, −34%, ρ 0.554). BFGS gets further faster
# (`method: bfgs, barrier: 1.0e-3, target_reduction: 0.57`: −57% at ρ 0.64 in 20 s; on the
# hard cap 0.9: −53%), but the barrier design falls in all 20 cells of the robustness matrix
# (every walk within 9 steps) and the hard-cap one in both cells tried, where this one walks
# as the exp design does (rigid σ 1e-3 0.3, MuJoCo 4 ms 0.0; 10 trials): the trust region
# keeps ξ near the exp design
h2: {w: 0.1, max_iter: 8, step: reduced}
