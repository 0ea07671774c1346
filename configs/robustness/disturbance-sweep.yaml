# Impact-velocity disturbances between the default grid's two levels (1e-3 and 1e-2 rad/s),
# rigid model, 10 trials: where a design's walks begin to fall. `bipedctl analyze` predicts
# it to first order (its "disturbance_tolerance": the σ at which the worst within-step
# margin's stationary spread equals the margin; a 100-step walk reaches that at about σ/2.5).
trials: 10
steps: 100
perturb: 0.01
seed: 0
cells:
  - {name: rigid-d1e-3, model: rigid, disturbance: 1.0e-3}
  - {name: rigid-d2e-3, model: rigid, disturbance: 2.0e-3}
  - {name: rigid-d3e-3, model: rigid, disturbance: 3.0e-3}
  - {name: rigid-d5e-3, model: rigid, disturbance: 5.0e-3}
  - {name: rigid-d1e-2, model: rigid, disturbance: 1.0e-2}
