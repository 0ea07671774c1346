# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.6491 in 7 iterations, every BMI step solved (exp.step_iterations 3000; at Ipopt's
# former cap of 300 the first steps stopped unsolved and the path depended on rounding: 0.668
# in 6 or 0.61, by machine and BLAS threads, issue 15); w = 1 reached 0.529 in 6.
# With up to 30 iterations (configs/paper.yaml, results/paper) the paper's weights reach
# 0.6925 (w = 0.05, 13 iterations), 0.5912 (0.1, 14) and 0.5158 (0.5, 13).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
# H2 (`design exp`, then `design h2 --from` it), in two H2 stages since session 37:
# 1. h2.first_stage, studies/biped3d-h2-touchdown.yaml (the default H2 stage of sessions
#    27–34): d[k] the touchdown heights, the whole state as output, BFGS at ρ ≤ 0.65 (730.8 →
#    75.07), into DIR/first-stage;
# 2. from it, the law with the rate-gain schedule (g₀ 0.1 over 30% of each phase: K_v low right
#    after an impact, where the references move fastest and the rate gains unload the new
#    stance foot; ρ 0.650 → 0.782), then Problem 2 with two terms on that map, by BFGS with
#    ρ ≤ 0.65:
#    - d[k] every state component after both impacts, the within-step contact margins'
#      relative use (friction cone and normal force along both stances) as output: an impact
#      model's error should not close a margin;
#    - d[k] the touchdown heights, the whole state as output, at weight 0.5: the walk's shift
#      on stairs or sunk-in ground (the DC gain (I − A)⁻¹B), which the margin output leaves free.
#    ρ 0.782 → 0.482, H2 808.9 → 141.5, the terms 112.9 and 170.3: the design of session 34's
#    studies/biped3d-margins-stairs.yaml, bit for bit.
# Sessions 35–36 ran stage 2 from the exp design itself (now studies/biped3d-h2-from-exp.yaml:
# 21 of the matrix's 24 cells with the controller's linear extension). From the touchdown
# design, with the extension, the −2 mm stairs and the soft grounds of 3–4 mm sink walk too
# (results/README.md, session 37).
disturbance_channels: impact_states
output: contact_margins
h2_terms:
  - {disturbance_channels: ground_height, output: state, weight: 0.5}
h2:
  method: bfgs
  max_rho: 0.65
  bfgs_iterations: 60
  rate_gain_schedule: {start: 0.1, fraction: 0.3}
  first_stage: biped3d-h2-touchdown.yaml
