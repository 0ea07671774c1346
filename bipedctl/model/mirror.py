"""The left/right mirror symmetry x → −x of a robot, as a signed permutation of q."""

from __future__ import annotations

import numpy as np

from bipedctl.config.robot import RobotSpec
from bipedctl.model.legs import mirror_partners


def mirror_matrix(spec: RobotSpec) -> np.ndarray:
    """S with q_mirrored = S q (S² = I). A rotation about axis a becomes one about
    −diag(−1, 1, 1) a (an axial vector under reflection); the partner joint's axis must
    be ± that, else the robot is not mirror symmetric (ValueError). The partners come
    from the legs' kinematic tree (:func:`bipedctl.model.legs.mirror_partners`)."""
    axes = {r.name: np.array(r.axis) for r in spec.base.rotation}
    axes |= {j.name: np.array(j.axis) for j in spec.joints}
    names = spec.coordinates
    partners = mirror_partners(spec)
    S = np.zeros((len(names), len(names)))
    for i, name in enumerate(names):
        partner = partners[name]
        image = -np.diag([-1.0, 1.0, 1.0]) @ axes[name]
        sign = float(image @ axes[partner])
        if abs(abs(sign) - 1) > 1e-9:
            raise ValueError(f"joints {name!r} and {partner!r} are not mirror images")
        S[names.index(partner), i] = np.sign(sign)
    return S
