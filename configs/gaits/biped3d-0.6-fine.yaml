# The default 3D gait on a finer NLP mesh: 60 shooting intervals, not expanded, refined 4x to
# the same 240-step production grid. Slow to design (about 10 min on 2 cores before the
# virtual-work dynamics; not re-measured since); kept to check the default's mesh.
robot: ../robots/biped3d.yaml
speed: 0.6
step_length: 0.40
step_width: 0.16
friction: 0.6
clearance: 0.04
intervals: 60
objective: cmt
landing_velocity: 0.5  # as the default gait
