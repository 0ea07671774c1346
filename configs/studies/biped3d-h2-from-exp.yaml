# The default study's H2 stage in sessions 35–36 (results/biped3d-h2-from-exp): from the exp
# design itself, the rate-gain schedule put in its law, then Problem 2 with the two terms of
# the default study (impact states → contact margins, touchdown heights → state at weight
# 0.5). Since session 37 the default study runs the touchdown-height stage first
# (h2.first_stage); with the controller's linear extension this one-stage design falls on
# the −2 mm stairs and the 1 mm footholds in 1 of 10 walks each (seed 3); the two-stage design
# walks the stairs 10 of 10 and holds about 2 mm more height on stairs up and on soft ground
# (results/README.md, session 37). Its exp section is the default study's.
# The paper's 3D example (Section VII): human = torso + right leg, prosthesis = left leg,
# 78 free output-matrix entries. w = 5 is the largest trust region (w shrinks by the accepted
# fraction of each step and grows back after full steps): on this gait ρ(ξ⁰) = 91.2 and it
# reaches 0.6491 in 7 iterations, every BMI step solved (exp.step_iterations 3000; at Ipopt's
# former cap of 300 the first steps stopped unsolved and the path depended on rounding: 0.668
# in 6 or 0.61, by machine and BLAS threads, issue 15); w = 1 reached 0.529 in 6.
# With up to 30 iterations (configs/paper.yaml, results/paper) the paper's weights reach
# 0.6925 (w = 0.05, 13 iterations), 0.5912 (0.1, 14) and 0.5158 (0.5, 13).
# Target ρ < 0.7, the paper's level (0.65), for a stability margin.
name: biped3d-h2-from-exp
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7}
# H2 (two stages from here: `design exp`, then `design h2 --from` it): the exp design's ξ under
# the law with the rate-gain schedule (g₀ 0.1 over 30% of each phase: K_v low right after an
# impact, where the references move fastest and the rate gains unload the new stance foot;
# ρ 0.649 → 0.774), then Problem 2 with two terms on that map, by BFGS with ρ ≤ 0.65:
# - d[k] every state component after both impacts, the within-step contact margins' relative
#   use (friction cone and normal force along both stances) as output: an impact model's error
#   should not close a margin;
# - d[k] the touchdown heights, the whole state as output, at weight 0.5: the walk's shift on
#   stairs or sunk-in ground (the DC gain (I − A)⁻¹B), which the margin output leaves free.
# In sessions 27–34 the H2 stage was the second term alone on the paper's law (now
# studies/biped3d-h2-touchdown.yaml; 12 of the robustness matrix's 24 cells). From the exp
# design: ρ 0.774 → 0.474, H2 920.6 → 153.6 (27 s); 17 of the 24 cells at fall rate 0, 10 trials
# (results/robustness-biped3d-h2; the same terms from the scheduled touchdown design: 20, on 5
# trials in the rigid cells; results/README.md, sessions 34 and 35).
disturbance_channels: impact_states
output: contact_margins
h2_terms:
  - {disturbance_channels: ground_height, output: state, weight: 0.5}
h2:
  method: bfgs
  max_rho: 0.65
  bfgs_iterations: 60
  rate_gain_schedule: {start: 0.1, fraction: 0.3}
