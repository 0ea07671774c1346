# Eight cells of the default grid that separate the 3D gaits tried in session 29 (see
# results/README.md, "Session 29"), 3 trials each: the start perturbation on rigid ground (σ
# 1e-3, saturation), the default compliant ground, MuJoCo 4 and 20 ms, the ±10% masses and
# the rigid ground cells. A screen of a few minutes per design pair, not a verdict: the
# default grid (configs/robustness/default.yaml, 10 trials) is the judge.
trials: 3
steps: 100
perturb: 0.01
seed: 0
trial_seconds: 900
cells:
  - {name: rigid-d1e-3, model: rigid, disturbance: 1.0e-3}
  - {name: saturation, model: rigid, torque_limit: gait, disturbance: 1.0e-3}
  - {name: compliant, model: compliant}
  - {name: mujoco-4ms, model: mujoco, contact: {time_constant: 0.004, foot_radius: 0.01, friction: 1.0}}
  - {name: mujoco-20ms, model: mujoco, contact: {time_constant: 0.02, foot_radius: 0.01, friction: 1.0}}
  - {name: mass-10pct, model: rigid, mass_error: 0.1}
  - {name: rigid-step-2mm, model: rigid, ground_step: -0.002}
  - {name: rigid-uneven-1mm, model: rigid, ground_roughness: 0.001}
