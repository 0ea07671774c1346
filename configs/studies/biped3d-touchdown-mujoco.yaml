# The touchdown design (biped3d-touchdown.yaml) designed on, besides the rigid map, MuJoCo's
# stride map at its 20 ms contact, measured by finite differences around its own cycle (1.37
# from x* in the balanced chart, ρ 1.771 at the touchdown design): one ξ, one margin for both
# (exp.across_models, reduced steps). The measured map borrows the rigid sensitivities and
# corrects them by Broyden's update from the models measured along the way (secant: true;
# without it five steps stalled at ρ 1.248 with the trust region collapsing to w 2.5e-5).
# Quick grid (10 trials): MuJoCo 20 ms falls 4 of 10 (the touchdown design 8), but the rigid
# stairs, footholds and masses and the compliant default ground fall more (results/README.md).
# The design stops when both maps are stable (ρ < 0.98); about 17 min on 2 cores:
#   bipedctl design exp configs/studies/biped3d-touchdown-mujoco.yaml \
#       --controller results/biped3d-touchdown-h2/controller.yaml --out results/biped3d-touchdown-mujoco
name: biped3d-touchdown-mujoco
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d-guarded.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 12, target_rho: 0.98, across_models: true, step: reduced}
disturbance_channels: ground_height
output: state
design_models:
  - {name: mujoco-20ms, model: mujoco, contact: {time_constant: 0.02, foot_radius: 0.01, friction: 1.0}, secant: true}
