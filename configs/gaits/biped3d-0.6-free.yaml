# The default 3D gait with both steps free (no left/right mirror imposed). Designed from the
# symmetric optimum mirrored, then re-solved warm for the production grid's timing; the
# refinement cancels its small turn per stride with a constant torque offset (~1e-4 N m)
# on the left step's swing hip. About 3.5 min on 2 cores.
robot: ../robots/biped3d.yaml
speed: 0.6
step_length: 0.40
step_width: 0.16
friction: 0.6
clearance: 0.04
intervals: 20
substeps: 12
expand: true
objective: cmt
landing_velocity: 0.5  # as the default gait
symmetric: false
