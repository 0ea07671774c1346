name: biped3d-prosthesis-only
robot: /work/main/configs/robots/biped3d.yaml
gait: /work/main/configs/gaits/biped3d-0.6.yaml
controller: /work/main/configs/controllers/biped3d-prosthesis-only.yaml
orbit: /work/main/configs/orbits/biped3d-0.6.npz
exp:
  w: 5.0
  max_iter: 20
