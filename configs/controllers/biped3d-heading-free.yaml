family: output_pd
kp: 300.0
kd: 35.0
subsystems:
  human:
    coordinates: [torso_roll, torso_pitch, right_hip_roll, right_hip_pitch, right_knee]
    free: [H]
  prosthesis:
    global_variables: [right_thigh_roll, left_thigh_roll]
    free: [H, H_hat]
