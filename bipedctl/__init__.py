"""bipedctl: robust decentralized feedback control design for bipedal walking.

Implements the iterative BMI method of Akbari Hamed & Gregg, "Decentralized
Feedback Controllers for Robust Stabilization of Periodic Orbits of Hybrid
Systems: Application to Bipedal Walking".
"""

import os

# One BLAS thread unless the user says otherwise, set before numpy loads: a BMI step
# that stops at Ipopt's iteration cap lands where rounding takes it, so multithreaded
# BLAS made designs irreproducible, and on 2 cores its spinning threads were slower.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
