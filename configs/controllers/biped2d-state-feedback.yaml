# Planar local state feedback (16): u_i = u*_i(θ) − K_i1 (x_i − x_d,i(θ)) − K_i2 (Ψ_i − Ψ_d,i(θ)).
# K_i1 acts on (q_i − q_d,i, q̇_i − q̇_d,i); K_i2 on (ψ_i − ψ_d,i, ψ̇_i − ψ̇_d,i) (prosthesis only).
# Initial: K_i1 = [kp S, kd S] on the actuated joints S, K_i2 = 0.
family: state_feedback
kp: 150.0
kd: 20.0
subsystems:
  human: {free: [K1]}
  prosthesis: {free: [K1, K2]}
