# A batch of planar runs of a few minutes, which CI runs: an exp design swept over the
# trust-region weight w, an H2 design from one of them, stride feedback for the H2 design,
# and a Monte Carlo walk of every exp design (the walk expands over the sweep of the run it
# names).
# Run: bipedctl batch configs/batches/planar.yaml --out out/batch-planar
study: ../studies/biped2d-exp.yaml
runs:
  - name: exp
    command: design exp
    sweep: {exp.w: [0.1, 0.5]}
    expect: ["final.spectral_radius < 1.0"]
  - name: h2
    command: design h2
    from: exp-w0.1
    expect: ["final.h2_norm < 2.6"]
  - name: stride
    command: design stride
    from: h2
    options: {iterations: 10}
    expect: ["spectral_radius.final < 1.0"]
  - name: walk
    command: simulate
    controller: exp
    options: {steps: 10, trials: 2, perturb: 0.005}
    expect: ["fall_rate <= 0"]
