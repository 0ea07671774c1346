# The paper's 3D layout (biped3d.yaml) with the contact guard (bipedctl/control/guard.py):
# where the law's torque would take the stance foot's ground reaction below 10% of the body
# weight or beyond a friction ratio of 0.5 (the gait's cone is 0.6), it is changed by the
# least torque that brings the force back. Along the orbit the tightest margin is 0.133 m g
# (right stance, end of step), so the guard is inactive there and ξ designs as for
# biped3d.yaml. The guard reads the whole state: a robot-level supervisor, not a
# decentralized law.
family: output_pd
kp: 300.0
kd: 35.0
contact_guard: {normal_force: 0.1, friction: 0.5}
subsystems:
  human: {free: [H]}
  prosthesis: {free: [H, H_hat]}
