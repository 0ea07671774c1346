"""The rigid simulator's double support (bipedctl/sim/rigid.py): a touchdown whose single-foot
impact would drive the trailing foot into the ground stops both feet instead, and the walk
goes on in double support until the trailing foot's load reaches zero."""

from pathlib import Path

import numpy as np

from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.sim.rigid import RigidSimulator

RESULTS = Path(__file__).parents[1] / "results"


def test_a_touchdown_the_trailing_foot_cannot_leave_goes_through_double_support(cache):
    """The touchdown design under the matrix's σ = 1e-2 cell, seed 2: its 14th touchdown
    used to end the walk ("trailing foot pushed into the ground after impact"). Now that
    phase starts with the trailing foot at rest (after a single impact it lifts at 0.05–0.4 m/s), and
    the walk completes its 16 steps."""
    st = Study.open(config_path("studies", "biped3d-touchdown"), RESULTS / "biped3d-touchdown-h2" / "controller.yaml")
    orbit, model = st.orbit(), st.model
    n = model.n
    rng = np.random.default_rng(2)  # the matrix's draws: start, then d[k]
    x0 = orbit.x_star.copy()
    x0[n:] += 0.01 * rng.normal(size=n)
    d = 1e-2 * rng.normal(size=(100, n))
    walk = RigidSimulator(model, orbit, st.layout, st.layout.xi0, friction=0.6).run(x0, 16, d, keep_trajectories=True)
    assert not walk.fell and walk.steps == 16 and walk.extras["double_supports"] == 1
    lift = [float(np.array(model.pinned(s).swing_foot(y[:n, 0], y[n:, 0])[1])[2, 0])
            for s, y in zip(walk.stances, walk.states, strict=True)]
    k = int(np.argmin(np.abs(lift)))
    assert k == 13 and abs(lift[k]) < 1e-9
    assert min(v for i, v in enumerate(lift) if i != k) > 0.05
