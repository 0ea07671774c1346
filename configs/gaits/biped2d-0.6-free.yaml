# Planar gait with both steps free (no left/right mirror imposed): 0.6 m/s, 0.40 m steps.
# Twice the NLP of the symmetric gait; a check that nothing downstream assumes symmetry.
robot: ../robots/biped2d.yaml
speed: 0.6
step_length: 0.40
friction: 0.6
clearance: 0.04
intervals: 30
objective: cmt
expand: true
symmetric: false
