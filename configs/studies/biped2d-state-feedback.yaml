# Planar example with the local state feedback (16) instead of output PD.
name: biped2d-state-feedback
robot: ../robots/biped2d.yaml
gait: ../gaits/biped2d-0.6.yaml
controller: ../controllers/biped2d-state-feedback.yaml
exp: {w: 0.1, max_iter: 10}
h2: {w: 0.1, max_iter: 3}
