# The default 3D gait (0.6 m/s, 0.40 m steps) with a soft landing: every coordinate's |q̈| at
# touchdown at most 60 rad/s². Unconstrained, the optimum whips the swing leg into the ground
# (knee −7.5 rad/s and −209 rad/s², foot 1.72 m/s forward at touchdown); every perturbation
# moves the impact time, and the pre-impact state moves with ẋ δt, so a millisecond timing
# error became a rad/s velocity error through the impact. With the bound the knee lands at
# 1.5 rad/s, the foot at 0.67 m/s forward, and the exp design walks in MuJoCo at 1 and 4 ms
# contact where the default gait's falls (see results/README.md, robustness).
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
landing_velocity: 0.5
landing_acceleration: 60
