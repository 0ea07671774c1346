# The paper's experiments (Section VII) on the 3D biped as one batch:
#   bipedctl batch configs/paper.yaml --out results/paper
# (results/README.md puts its figures next to the paper's).
workers: 2
study: studies/biped3d-h2-paper.yaml  # the default study with the paper's H2 problem (its exp settings are the default's)
runs:
  # Section VII-B: exponential stabilization with the paper's three trust-region weights
  - name: exp
    command: design exp
    sweep: {exp.w: [0.05, 0.1, 0.5]}
    set: {exp.max_iter: 30}
  # Section VII-C: H2 (the COM-velocity output) from the w = 0.1 design
  - name: h2
    command: design h2
    from: exp-w0.1
    expect: ["final.spectral_radius < 1"]
  # Section VII-E: only the prosthesis is designed (human gains frozen), without and with
  # the thighs' roll
  - name: prosthesis-only
    command: design exp
    study: studies/biped3d-prosthesis-only.yaml
  - name: prosthesis-only-roll
    command: design exp
    study: studies/biped3d-prosthesis-only-roll.yaml
  # 100-step walks of the w = 0.1 exp design and the H2 design: rigid, and on compliant
  # (LuGre) ground, where the paper's walk settles near a cycle of its own (Fig. 7)
  - name: rigid-walk
    command: simulate
    controller: exp-w0.1
    compare: [h2]
    options: {steps: 100, perturb: 0.002}
  - name: compliant-walk
    command: simulate
    controller: exp-w0.1
    compare: [h2]
    options: {model: compliant, steps: 100}
  # Section VII-D: impact-velocity disturbances, exp against H2, the same seeds for both
  - name: disturbances
    command: simulate
    controller: exp-w0.1
    compare: [h2]
    options: {steps: 100, perturb: 0.002, disturbance: 0.001, trials: 10}
