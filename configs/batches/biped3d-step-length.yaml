# The touchdown study's two design stages (the default study's in sessions 27–34)
# on the 3D gait at five step lengths (0.6 m/s), each
# pair screened on configs/robustness/gait-screen.yaml (session 29, results/README.md). The
# exp target is 0.6 at every length, so that each H2 stage starts below its cap ρ ≤ 0.65
# (at 0.40 m this is not the shipped default design, whose exp stage stops at 0.7: 0.649).
# Each gait is designed by the batch (its orbit is not shipped): about 30 s each.
#   bipedctl batch configs/batches/biped3d-step-length.yaml --out results/batch-biped3d-step-length
study: ../studies/biped3d-h2-touchdown.yaml  # the default study in sessions 27–34 (its exp stage is today's)
runs:
  - name: exp
    command: design exp
    sweep: {gait.step_length: [0.32, 0.34, 0.36, 0.38, 0.4]}
    set: {exp.target_rho: 0.6}
    expect: ["final.spectral_radius < 0.6"]
  - name: h2
    command: design h2
    from: exp
    expect: ["final.spectral_radius <= 0.65"]
  - name: screen
    command: robustness
    controller: exp
    compare: [h2]
    options: {grid: ../robustness/gait-screen.yaml}
