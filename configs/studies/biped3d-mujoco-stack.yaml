# The rigid map stacked with MuJoCo 4 ms's stride map, measured by finite differences around
# its own fixed point (design_models, exp.across_models), every step on the reduced form. From
# the reduced design (results/biped3d-exp-reduced) one step (35 s) takes MuJoCo's cycle from
# ρ 1.124 to 0.697 and the rigid map from 0.483 to 0.366:
#   bipedctl design exp configs/studies/biped3d-mujoco-stack.yaml \
#       --controller results/biped3d-exp-reduced/controller.yaml --out out/mujoco-stack
# It then walks MuJoCo 4 ms (and µ 0.5) in 10 of 10 and loses MuJoCo 1 ms, compliant k 1e8 and
# damping 20 and the 2 cm feet (results/README.md): the design fixes the model it is designed
# against. At that start the 20 ms and compliant models have no cycle to stack.
name: biped3d-mujoco-stack
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 12, target_rho: 0.7, across_models: true, step: reduced}
design_models:
  - {name: mujoco-4ms, model: mujoco, contact: {time_constant: 0.004, foot_radius: 0.01, friction: 1.0}}
