# The touchdown design (biped3d-touchdown.yaml) designed on, besides the rigid map, the stride
# maps of sample robots of the ±10% mass cells (every link's mass and inertia scaled by
# U(0.9, 1.1), independent of the matrix's draws), each measured by finite differences around
# its own cycle with the design's law and orbit: one ξ, one margin for all (exp.across_models,
# reduced steps, secant-corrected sensitivities). Of seeds 100-102 at the touchdown design
# (`bipedctl analyze`, 15 chord-Newton iterations): 100 walks a cycle 1.55 from x* (balanced
# chart) with ρ 1.81, 102 one 0.30 away with ρ 0.63, and 101 has no cycle the search reaches
# (residual 1.0), so the study stacks 100 and 102.
# NOT A WORKING DESIGN: `design exp` on it stops at its first step: no fraction of it, at w
# down to w/10⁴, lowered the stacked ρ 1.773 (sample 100's), and both sample models then
# measured NaN at the start ξ, searched from the last trial's fixed points (22 min on 2 cores;
# results/README.md). Kept for `bipedctl analyze`, which
# reports where each sample robot's cycle sits and the ρ of its stride map there:
#   bipedctl analyze configs/studies/biped3d-touchdown-masses.yaml \
#       --controller results/biped3d-touchdown-h2/controller.yaml --out out/analyze-masses
name: biped3d-touchdown-masses
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-guarded.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 12, target_rho: 0.6, across_models: true, step: reduced}
disturbance_channels: ground_height
output: state
design_models:
  - {name: masses-100, model: rigid, mass_error: 0.1, seed: 100, secant: true, newton: 15}
  - {name: masses-102, model: rigid, mass_error: 0.1, seed: 102, secant: true, newton: 15}
