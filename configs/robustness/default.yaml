# The default robustness matrix of `bipedctl robustness` (see bipedctl/config/robustness.py).
# Every cell walks each controller `trials` times for `steps` steps from x* with the initial
# velocities perturbed by N(0, perturb²) (the same seeds for every controller).
trials: 10
steps: 100
perturb: 0.01
seed: 0
# a walk still running after this many seconds stops and counts against its cell (a guarded
# compliant 100-step walk takes 2–3 min on one core; one at µ 0.4 once ran for over 28 min)
trial_seconds: 900
cells:
  # rigid impacts, impact-velocity disturbances d[k] ~ N(0, σ²) after every L→R impact
  - {name: rigid-d1e-3, model: rigid, disturbance: 1.0e-3}
  - {name: rigid-d1e-2, model: rigid, disturbance: 1.0e-2}
  # the project's compliant ground (Hunt–Crossley + LuGre), configs/contact/default.yaml and variations
  - {name: compliant, model: compliant}
  - {name: compliant-k1e6, model: compliant, contact: {stiffness: 1.0e6}}
  - {name: compliant-k1e8, model: compliant, contact: {stiffness: 1.0e8}}
  - {name: compliant-b2, model: compliant, contact: {damping: 2.0}}
  - {name: compliant-b20, model: compliant, contact: {damping: 20.0}}
  - {name: compliant-mu0.4, model: compliant, contact: {mu_static: 0.5, mu_coulomb: 0.4}}
  - {name: compliant-mu1.0, model: compliant, contact: {mu_static: 1.2, mu_coulomb: 1.0}}
  # MuJoCo soft contact at sphere feet: time constant (solref[0]), radius, friction
  - {name: mujoco-1ms, model: mujoco, contact: {time_constant: 0.001, foot_radius: 0.01, friction: 1.0}}
  - {name: mujoco-4ms, model: mujoco, contact: {time_constant: 0.004, foot_radius: 0.01, friction: 1.0}}
  - {name: mujoco-20ms, model: mujoco, contact: {time_constant: 0.02, foot_radius: 0.01, friction: 1.0}}
  - {name: mujoco-4ms-r2cm, model: mujoco, contact: {time_constant: 0.004, foot_radius: 0.02, friction: 1.0}}
  - {name: mujoco-4ms-mu0.5, model: mujoco, contact: {time_constant: 0.004, foot_radius: 0.01, friction: 0.5}}
  # near-rigid MuJoCo (1 mm spheres, 1 ms contact, 0.1 ms step, 0.25 ms control): the closest
  # to the project's point feet; the 1 cm spheres above roll about 5 mm per step, which helps
  # some designs (the soft-landing exp walks 1 ms with them and falls with these) and not others
  - {name: mujoco-1ms-r1mm, model: mujoco, contact: {time_constant: 0.001, foot_radius: 0.001, friction: 1.0, timestep: 0.0001, control_period: 0.00025}}
  # the two rigid cells with the most falls, in code we did not write: near-rigid MuJoCo with
  # the rigid cells' friction (the gait's µ 0.6), impact-velocity disturbances σ = 1e-2 after
  # every L→R switch, and the ±10% masses (in MuJoCo too, the law and orbit stay the design's)
  - {name: mujoco-1ms-r1mm-d1e-2, model: mujoco, disturbance: 1.0e-2, contact: {time_constant: 0.001, foot_radius: 0.001, friction: 0.6, timestep: 0.0001, control_period: 0.00025}}
  - {name: mujoco-1ms-r1mm-mass10, model: mujoco, mass_error: 0.1, contact: {time_constant: 0.001, foot_radius: 0.001, friction: 0.6, timestep: 0.0001, control_period: 0.00025}}
  # model mismatch on rigid ground: link masses and inertias off by up to ±10% (the orbit and
  # the law stay the design's); torque saturation at the gait's torque limit
  - {name: mass-10pct, model: rigid, mass_error: 0.1}
  - {name: saturation, model: rigid, torque_limit: gait, disturbance: 1.0e-3}
  # rigid ground that is not flat: stairs of ±2 mm per step, and footholds at heights
  # N(0, 1 mm²). Millimetres at touchdown are what the shipped designs are most sensitive to
  # (issue "Robust beyond the rigid model"; not a model of soft ground, which gives the
  # height back: the paper-gait exp design walks compliant ground and falls on 1 mm stairs)
  - {name: rigid-step+2mm, model: rigid, ground_step: 0.002}
  - {name: rigid-step-2mm, model: rigid, ground_step: -0.002}
  - {name: rigid-uneven-1mm, model: rigid, ground_roughness: 0.001}
  # the same grounds in near-rigid MuJoCo (µ 0.6, as the rigid cells): a plane per foot, the
  # swinging foot's moved to its next touchdown height once it has left the ground
  - {name: mujoco-1ms-r1mm-step-2mm, model: mujoco, ground_step: -0.002, contact: {time_constant: 0.001, foot_radius: 0.001, friction: 0.6, timestep: 0.0001, control_period: 0.00025}}
  - {name: mujoco-1ms-r1mm-uneven-1mm, model: mujoco, ground_roughness: 0.001, contact: {time_constant: 0.001, foot_radius: 0.001, friction: 0.6, timestep: 0.0001, control_period: 0.00025}}
