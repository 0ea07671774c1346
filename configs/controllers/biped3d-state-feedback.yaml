# The paper's 3D split with local state feedback (16): human K_11 ∈ R^{3×12} (no Ψ),
# prosthesis K_21 ∈ R^{3×6}, K_22 ∈ R^{3×8} (roll and yaw of both thighs and their rates):
# 78 entries per phase, ξ ∈ R^156. Initial: K_i1 = [kp S, kd S] on the actuated joints.
family: state_feedback
# kp / kd as biped3d.yaml
kp: 300.0
kd: 35.0
subsystems:
  human: {free: [K1]}
  prosthesis: {free: [K1, K2]}
