"""The contact guard (bipedctl/control/guard.py): the affine ground reaction against the model's
own, the guard inactive along the orbit (the law and the design unchanged), its torques inside
the contact conditions where the paper's law leaves them, and its spec errors."""

from pathlib import Path

import casadi as cs
import numpy as np
import pytest
from specs import study_spec
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.controller import ControllerSpec
from bipedctl.config.loader import config_path
from bipedctl.control.guard import ground_force_affine, guarded, orbit_slack
from bipedctl.control.layout import ControllerLayout
from bipedctl.sim.law import PhaseLaw

GUARD = {"normal_force": 0.1, "friction": 0.5}


@pytest.mark.parametrize("stance", ["R", "L"])
def test_ground_force_is_affine_in_the_torques(model, stance, rng):
    n, m = model.n, len(model.actuators)
    P = model.pinned(stance)
    x, u = cs.MX.sym("x", 2 * n), cs.MX.sym("u", m)
    F0, G = ground_force_affine(P, model.input_matrix, x[:n], x[n:])
    f = cs.Function("f", [x, u], [F0 + G @ u, P.grf(x[:n], x[n:], P.forward_dynamics(x[:n], x[n:], u))])
    for _ in range(5):
        xs, us = rng.normal(size=2 * n), 50 * rng.normal(size=m)
        affine, direct = (np.array(v).ravel() for v in f(xs, us))
        np.testing.assert_allclose(affine, direct, rtol=1e-9, atol=1e-8 * np.abs(direct).max())


@pytest.mark.parametrize("name", ["biped2d", "biped3d"])
def test_guarded_torques_meet_both_conditions(model2d, model3d, name, rng):
    """From torques far outside, the guarded ones keep F_z ≥ f_min and |F_t| ≤ µ F_z, with the
    least torque change: orthogonal to G's null space."""
    model = {"biped2d": model2d, "biped3d": model3d}[name]
    n, m = model.n, len(model.actuators)
    P = model.pinned("R")
    x, u = cs.MX.sym("x", 2 * n), cs.MX.sym("u", m)
    F0, G = ground_force_affine(P, model.input_matrix, x[:n], x[n:])
    weight = model.total_mass * model.spec.gravity
    f = cs.Function("f", [x, u], [guarded(u, F0, G, 0.1 * weight, 0.5), F0, G])
    moved = 0
    for _ in range(20):
        xs, us = 0.3 * rng.normal(size=2 * n), 200 * rng.normal(size=m)
        ug, F0v, Gv = (np.array(v) for v in f(xs, us))
        F, Fraw = ((F0v + Gv @ w).ravel() for w in (ug, us[:, None]))
        assert F[2] >= 0.1 * weight - 1e-6 * weight
        assert np.hypot(F[0], F[1]) <= 0.5 * F[2] + 1e-6 * weight
        ok = Fraw[2] >= 0.1 * weight and np.hypot(Fraw[0], Fraw[1]) <= 0.5 * Fraw[2]
        moved += not ok
        null = np.linalg.svd(Gv)[2][np.linalg.matrix_rank(Gv):]
        assert np.abs(null @ (ug.ravel() - us)).max() <= 1e-8 * np.abs(us).max()
        if ok:  # inside already: untouched
            np.testing.assert_allclose(ug.ravel(), us, rtol=0, atol=1e-12)
    assert moved >= 5  # the draws did test the projection


def test_guard_leaves_the_orbit_and_the_law_unchanged(study, orbit):
    lay = study.layout
    guarded_layout = ControllerLayout.build(study.model, lay.spec.model_copy(
        update={"contact_guard": ControllerSpec.model_validate({**lay.spec.model_dump(), "contact_guard": GUARD})
                .contact_guard}))
    slack, _, _ = orbit_slack(study.model, orbit, **GUARD)
    assert slack > 0
    for s in ("R", "L"):
        plain, law = (PhaseLaw(study.model, orbit, la, s, lay.xi0).fn for la in (lay, guarded_layout))
        nodes = orbit.phase(s).nodes
        for k in range(0, nodes.shape[1], 5):
            off = nodes[:, k] + 1e-3 * np.sin(np.arange(nodes.shape[0]) + k)  # near the orbit too
            for xk in (nodes[:, k], off):
                assert float(np.abs(np.array(law(xk, nodes[:, 0]) - plain(xk, nodes[:, 0]))).max()) == 0.0


def _study_with(tmp_path, guard) -> str:
    import yaml

    ctl = yaml.safe_load(config_path("controllers", "biped2d").read_text())
    ctl["contact_guard"] = guard
    (tmp_path / "ctl.yaml").write_text(yaml.safe_dump(ctl))
    st = study_spec("biped2d-exp") | {"controller": str(tmp_path / "ctl.yaml")}
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(st))
    return str(tmp_path / "study.yaml")


@pytest.mark.parametrize("guard, message", [
    ({"normal_force": 1.5}, "normal_force"),
    ({"friction": -0.1}, "friction"),
    ({"normal_force": 0.1, "slack": 1}, "slack"),
    ({"normal_force": 0.1, "friction": 0.01}, "the orbit itself breaks"),
])
def test_bad_guard_exits_2_and_writes_nothing(tmp_path, cache, guard, message):
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["design", "exp", _study_with(tmp_path, guard), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert message in " ".join(r.output.split()) and "Traceback" not in r.output
    assert not out.exists()


def test_the_guard_keeps_a_3d_walk_the_paper_law_loses_at_its_first_impact(cache):
    """The shipped 3D exp design from a 0.01 rad/s start perturbation (the robustness matrix's
    seed 3): the paper's law turns the post-impact normal force negative (−360 N) and the
    walk ends at the first impact; with the guard the same start walks on."""
    import yaml

    from bipedctl.cli.study import Study
    from bipedctl.sim.rigid import RigidSimulator

    design = Path(__file__).parents[1] / "results" / "biped3d-exp" / "controller.yaml"
    plain = Study.open(None, design)
    spec = yaml.safe_load(design.read_text())
    guarded_spec = ControllerSpec.model_validate({**spec, "contact_guard": GUARD})
    guarded_layout = ControllerLayout.build(plain.model, guarded_spec)
    orbit = plain.orbit()
    n = plain.model.n
    x0 = orbit.x_star.copy()
    x0[n:] += 0.01 * np.random.default_rng(3).normal(size=n)
    walks = {name: RigidSimulator(plain.model, orbit, lay, lay.xi0).run(x0, 4)
             for name, lay in (("plain", plain.layout), ("guarded", guarded_layout))}
    assert walks["plain"].fell and walks["plain"].reason == "fell: stance foot lifted" and walks["plain"].steps == 1
    assert not walks["guarded"].fell and walks["guarded"].steps == 4
