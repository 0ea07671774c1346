# Local state feedback (16) on the paper's 3D decentralization: K_i1, K_i2 per subsystem and
# stance phase, ξ ∈ R^156. w = 5, the trust region's largest radius, as in biped3d-exp.yaml.
name: biped3d-state-feedback
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-state-feedback.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20}
h2: {w: 0.1, max_iter: 3}
