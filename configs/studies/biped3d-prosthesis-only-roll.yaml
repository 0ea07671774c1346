# Section VII-E: human part frozen, prosthesis designed (42 free entries).
name: biped3d-prosthesis-only-roll
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-prosthesis-only-roll.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20}
