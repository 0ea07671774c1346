# Planar example on a free (non-mirrored) two-step gait.
name: biped2d-free
robot: ../robots/biped2d.yaml
gait: ../gaits/biped2d-0.6-free.yaml
controller: ../controllers/biped2d.yaml
exp: {w: 0.1, max_iter: 10}
h2: {w: 0.1, max_iter: 3}
