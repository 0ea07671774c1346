# The default 3D study with the whole state as the H2 performance output (C = I instead of
# the COM velocity): design h2 --from an exp design of biped3d-exp. It minimizes how far
# impact disturbances push every coordinate, not only the COM velocity (see results/README.md).
name: biped3d-h2-state
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
output: state
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
h2: {w: 0.1, max_iter: 8}
