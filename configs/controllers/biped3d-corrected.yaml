# The paper's 3D layout (biped3d.yaml) with the post-impact correction: each phase starts by
# blending out the output errors and rates the impact or stance switch left, over the first
# 30% of its θ range (bipedctl/control/correction.py), instead of tracking them at once.
family: output_pd
kp: 300.0
kd: 35.0
impact_correction: 0.3
subsystems:
  human: {free: [H]}
  prosthesis: {free: [H, H_hat]}
