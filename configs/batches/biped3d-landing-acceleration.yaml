# The touchdown study's two design stages (the default study's in sessions 27–34)
# on the 3D gait with every |q̈| at touchdown bounded
# (gait.landing_acceleration: the default gait lands with 209 rad/s² at the swing knee), each
# pair screened on configs/robustness/gait-screen.yaml (session 30, results/README.md). The
# bound was the lead for the rigid start-perturbation falls: a late touchdown reads the orbit's
# end-of-step velocity slope (155–163 rad/s per rad of θ) as rad/s velocity errors.
# Each gait is designed by the batch (its orbit is not shipped): about 45–60 s each.
#   bipedctl batch configs/batches/biped3d-landing-acceleration.yaml --out results/batch-biped3d-landing-acceleration
study: ../studies/biped3d-h2-touchdown.yaml  # the default study in sessions 27–34 (its exp stage is today's)
runs:
  - name: exp
    command: design exp
    sweep: {gait.landing_acceleration: [60, 100, 140]}
  - name: h2
    command: design h2
    from: exp
  - name: screen
    command: robustness
    controller: exp
    compare: [h2]
    options: {grid: ../robustness/gait-screen.yaml}
