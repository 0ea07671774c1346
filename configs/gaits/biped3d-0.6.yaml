# Default 3D gait: 0.6 m/s with 0.40 m steps, as in the paper's Section VII-A.
# 20 shooting intervals with the whole NLP expanded to SX, refined 12x by Newton to the
# 240-step production grid; the refinement's small shift of step length and duration is
# removed by moving the NLP optimum along its first-order sensitivity to the targets.
# Cold start on 2 cores: about 50 s (see results/bench.json).
# The swing foot lands at 0.5 m/s downward (the optimum at the 0.02 bound lands at 0.2): the
# impact time moves by δz / v_z for a foot-height error δz, so a slow landing makes the stride
# map hypersensitive to it. At 0.2 m/s, 2 of 6 random 0.005 velocity perturbations walked 30
# rigid steps; at 0.5, 6 of 6 (each with ξ designed for it, kp 150 / kd 20).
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
