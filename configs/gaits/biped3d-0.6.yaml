# Default 3D gait: 0.6 m/s with 0.40 m steps, as in the paper's Section VII-A.
# 20 shooting intervals with the whole NLP expanded to SX, refined 12x by Newton to the
# 240-step production grid; the refinement's small shift of step length and duration is
# removed by moving the NLP optimum along its first-order sensitivity to the targets.
# Cold start on 2 cores: about 50 s (see results/bench.json).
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
