# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.668 in 6 iterations; w = 1 reaches 0.529 in 6 (twice the time), the paper's
# w = 0.1 0.691 in 6, and w = 0.05 collapses its trust region at ρ 1.25 (see the -w* studies).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8}
