# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 1.0: on this gait the paper's w = 0.1 stalls at
# ρ ≈ 1.18 after 21 iterations (see biped3d-exp-w0.1.yaml). Target ρ < 0.7, the paper's
# level (0.65), for a stability margin.
name: biped3d-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 1.0, max_iter: 15, target_rho: 0.7}
h2: {w: 0.1, max_iter: 3}
