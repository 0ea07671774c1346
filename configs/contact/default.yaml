# Compliant ground for `bipedctl simulate --model compliant` (see bipedctl/config/contact.py).
# Hunt–Crossley normal force: ~1.7 mm static penetration under a 75 kg body on one foot.
stiffness: 1.0e7      # N/m^1.5
exponent: 1.5
damping: 5.0          # s/m
# normalized LuGre friction (coefficients per unit normal force)
mu_static: 0.8
mu_coulomb: 0.6
stribeck_velocity: 0.01   # m/s
sigma0: 1000.0        # 1/m: ~0.6 mm bristle deflection at the Coulomb limit
sigma1: 20.0          # s/m
sigma2: 0.0           # s/m
switch_force: 0.5     # the controller switches stance when the new foot carries half the body weight
control_period: 0.001 # s
