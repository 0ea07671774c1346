# The default 3D gait (0.6 m/s, 0.40 m steps) designed fast: 20 shooting intervals with the
# whole NLP expanded to SX, then refined 12× to the same 240-step production grid as the
# default. Measured cold start on 2 cores: 134 s (the default, 60 intervals unexpanded:
# 748–867 s); CMT 0.0442; the refinement moves the speed to 0.5988 (RK4 error of the coarse
# grid).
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
