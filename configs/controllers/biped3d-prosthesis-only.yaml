# Section VII-E: the human part is frozen at its shape-variable outputs; only the
# prosthesis's 21 entries per phase (42 in all) are designed.
family: output_pd
# kp / kd as biped3d.yaml
kp: 300.0
kd: 35.0
subsystems:
  human: {free: []}
  prosthesis: {free: [H, H_hat]}
