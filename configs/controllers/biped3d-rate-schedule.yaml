# The paper's 3D layout (biped3d.yaml) with the rate gains lowered at the start of each phase
# (bipedctl/control/schedule.py): K_v scaled by g(σ) rising from 0.1 at the impact to 1 at
# 30% of the phase. Right after an impact the references move fastest, and K_v turns a phase
# error into the torque that unloads the new stance foot (results/README.md, sessions 29
# and 32). g depends on θ alone: the law stays decentralized and the orbit invariant.
family: output_pd
kp: 300.0
kd: 35.0
rate_gain_schedule: {start: 0.1, fraction: 0.3}
subsystems:
  human: {free: [H]}
  prosthesis: {free: [H, H_hat]}
