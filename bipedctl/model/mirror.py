"""The left/right mirror symmetry x → −x of a robot, as a signed permutation of q."""

from __future__ import annotations

import numpy as np

from bipedctl.config.robot import RobotSpec
from bipedctl.model.legs import mirror_partners
from bipedctl.model.robot import RobotModel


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


def mirror_asymmetry(model: RobotModel, samples: int = 4, seed: int = 0) -> float:
    """How far the robot's dynamics are from mirror symmetric: the largest relative difference
    between left-stance accelerations of mirrored states and the mirrored right-stance ones,
    ‖q̈_L(S x, S_u u) − S q̈_R(x, u)‖ / ‖q̈_R‖, on random states (0 for an exact mirror
    image; a symmetric gait's left step is the right one mirrored, exact only then)."""
    S = mirror_matrix(model.spec)
    act = model.index(model.actuators)
    Su = S[np.ix_(act, act)]
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        q, qd = rng.uniform(-0.3, 0.3, model.n), rng.uniform(-1, 1, model.n)
        u = rng.uniform(-10, 10, len(act))
        right = np.array(model.pinned("R").forward_dynamics(q, qd, u)).ravel()
        left = np.array(model.pinned("L").forward_dynamics(S @ q, S @ qd, Su @ u)).ravel()
        worst = max(worst, float(np.linalg.norm(left - S @ right) / max(np.linalg.norm(right), 1e-12)))
    return worst
