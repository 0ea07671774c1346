name: biped3d-exp
robot: /work/main/configs/robots/biped3d.yaml
gait: /work/main/configs/gaits/biped3d-0.6.yaml
controller: /work/main/configs/controllers/biped3d.yaml
orbit: /work/main/configs/orbits/biped3d-0.6.npz
exp:
  w: 5.0
  max_iter: 20
  target_rho: 0.7
h2:
  w: 0.1
  max_iter: 8
