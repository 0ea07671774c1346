# The default 3D study (configs/studies/biped3d-exp.yaml) with every exponential BMI step
# solved on its smooth reduced form (exp.step: reduced, bipedctl/bmi/nonsmooth.py
# ReducedExpStep): W is the Lyapunov certificate of Â/r, and BFGS minimizes
# −w(1 − r²) + ‖Δξ‖² + δ w tr W_r over (Δξ, r) until its gradient vanishes. ρ 91.2 → 0.4831
# in 8 steps (H2 5.48), each step under 1 s, where the Cholesky NLP's steps take 55–531
# Ipopt iterations (0.6–7.2 s) to 0.6491 (H2 8.01). The robustness matrix passes as many
# cells as the default design's, not the same ones (results/README.md).
name: biped3d-exp-reduced
robot: ../robots/biped3d.yaml
gait: ../gaits/biped3d-0.6.yaml
controller: ../controllers/biped3d.yaml
orbit: ../orbits/biped3d-0.6.npz
exp: {w: 5.0, max_iter: 20, target_rho: 0.7, step: reduced}
h2: {w: 0.1, max_iter: 8, step: reduced, max_rho: 0.7}
