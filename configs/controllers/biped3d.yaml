# The paper's 3D layout (Section VII-A): human H_1 in R^{3x6} (no ψ), prosthesis
# H_2 in R^{3x3}, Ĥ_2 in R^{3x4} (roll and yaw of both thighs): 39 entries per phase,
# ξ in R^78. Initial ξ⁰: outputs = the actuated joint angles (shape variables).
family: output_pd
# kp 300 / kd 35 (was 150 / 20): with ξ designed for each pair on the default gait, 150 / 20
# fell in 2 of 6 rigid runs under 1e-3 impact disturbances and after 13 steps on compliant
# ground; 300 / 35 walked all 6 and 100 compliant steps (500 / 45: compliant fell after 10).
kp: 300.0
kd: 35.0
# Past the end of the orbit's step (a touchdown later than the orbit's: lower ground, or a
# start error that lifts the swing foot) the references continue along their tangent, not
# with the end's curvature: seed 3 of the robustness matrix touched down 4% of a step late,
# the curvature had driven the landing swing leg 2–3 rad/s off, and the next stance foot
# left the friction cone at once (session 36; bipedctl/sim/law.py). On the orbit the law
# is unchanged, so is the stride map every design stage reads.
reference_extension: linear
subsystems:
  human: {free: [H]}
  prosthesis: {free: [H, H_hat]}
