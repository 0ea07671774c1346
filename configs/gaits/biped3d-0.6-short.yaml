# The default 3D gait (0.6 m/s) with 0.32 m steps instead of 0.40: a faster cadence (0.533 s
# steps, not 0.667). Measured with the default study's two design stages on it
# (configs/studies/biped3d-short-steps.yaml, results/README.md "Session 29"): both designs
# walk the rigid σ = 1e-3 and saturation cells in 10 of 10, where the default gait's designs
# fall in 3–4 of 10 from the matrix's start perturbation (the stance foot unloading at the
# start of step 2), and both fall on the default compliant ground, which the default H2
# design walks.
robot: ../robots/biped3d.yaml
speed: 0.6
step_length: 0.32
step_width: 0.16
friction: 0.6
clearance: 0.04
intervals: 20
substeps: 12
expand: true
objective: cmt
landing_velocity: 0.5
