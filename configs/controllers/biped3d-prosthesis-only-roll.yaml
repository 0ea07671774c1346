# Section VII-E, second scenario: the human's (frozen) hip-roll output also feeds back the
# torso roll (y_1[0] = torso roll + right hip roll); only the prosthesis's 42 entries are free.
family: output_pd
# kp / kd as biped3d.yaml
kp: 300.0
kd: 35.0
subsystems:
  human:
    free: []
    phases:
      R: {H: [[0, 1, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]}
      L: {H: [[0, 1, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1]]}
  prosthesis: {free: [H, H_hat]}
