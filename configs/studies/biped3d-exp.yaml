# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.668 in 6 iterations (0.61 on some machines, issue 15); w = 1 reaches 0.529 in 6.
# With up to 30 iterations (configs/paper.yaml, results/paper) the paper's weights reach
# 0.6925 (w = 0.05, 13 iterations), 0.5912 (0.1, 14) and 0.5158 (0.5, 13).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8}
