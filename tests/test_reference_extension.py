"""The references past the orbit's θ range (bipedctl/sim/law.py, the controller's
``reference_extension``), on the planar orbit: linear continues along the tangent at the
nearer end, quadratic with the end's curvature too; inside the range both laws are the same
function, and the linear law still linearizes to the design's stride map (the option acts
off the orbit only)."""

import casadi as cs
import numpy as np
import pytest
from specs import law_option_fixtures

from bipedctl.config.controller import ControllerSpec
from bipedctl.config.errors import ConfigError
from bipedctl.control.layout import ControllerLayout, controller_yaml, load_controller
from bipedctl.sim.law import PhaseLaw, _tangent_beyond

layout, plant = law_option_fixtures(reference_extension="linear")


def test_tangent_beyond_the_range_and_the_spline_inside(rng):
    grid = np.linspace(-0.5, 1.5, 41)
    data = rng.normal(size=(41, 2))
    spline = cs.interpolant("s", "bspline", [grid], data.ravel(order="C"))
    th = cs.MX.sym("th")
    f = cs.Function("f", [th], [_tangent_beyond(spline, th, 0.0, 1.0)])
    ends = cs.Function("ends", [th], [spline(th), cs.jacobian(spline(th), th)])
    for t in rng.uniform(0, 1, 5):
        np.testing.assert_array_equal(np.array(f(t)), np.array(spline(t)))
    for end, t in ((0.0, -0.3), (1.0, 1.2), (1.0, 1.01)):
        s0, d0 = (np.array(v) for v in ends(end))
        np.testing.assert_allclose(np.array(f(t)), s0 + d0 * (t - end), atol=1e-12)


def test_laws_agree_inside_the_range_and_part_past_the_end(study, orbit, layout, rng):
    """At states of the orbit's phases (θ inside) the two laws give the same torque; past
    the end, where the orbit's references still bend, they do not."""
    quad = layout.spec.model_copy(update={"reference_extension": "quadratic"})
    other = ControllerLayout.build(study.model, quad)
    xi = layout.xi0 + 0.3 * rng.normal(size=layout.xi0.shape)
    n = study.model.n
    for s in ("R", "L"):
        lin, qu = PhaseLaw(study.model, orbit, layout, s, xi), PhaseLaw(study.model, orbit, other, s, xi)
        nodes = orbit.phase(s).nodes
        start = nodes[:, 0]
        for k in rng.choice(np.arange(1, nodes.shape[1] - 1), 5, replace=False):
            x = nodes[:, k] + np.concatenate([np.zeros(n), 0.05 * rng.normal(size=n)])
            np.testing.assert_allclose(np.array(lin.fn(x, start)), np.array(qu.fn(x, start)), rtol=1e-12, atol=1e-12)
        c = np.asarray(orbit.phase(s).law.c, dtype=float)
        late = nodes[:, -1].copy()
        late[:n] += 0.1 * (late[n:] / np.linalg.norm(late[n:])) * np.sign(c @ late[n:])  # ahead along q̇
        assert c @ late[:n] > c @ nodes[:n, -1]
        gap = np.abs(np.array(lin.fn(late, start)) - np.array(qu.fn(late, start))).max()
        assert gap > 1e-3 * np.abs(np.array(qu.fn(late, start))).max()


def test_simulator_law_linearizes_to_the_production_map(plant, orbit, study, check_simulator_linearization):
    check_simulator_linearization(plant, orbit, study.model)


def test_extension_round_trips_and_absent_means_quadratic(study, layout, tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(controller_yaml(layout, layout.xi0))
    assert "reference_extension: linear" in f.read_text()
    assert load_controller(f).reference_extension == "linear"
    f.write_text("family: output_pd\nsubsystems: {human: {}, prosthesis: {}}\n")
    assert load_controller(f).reference_extension == "quadratic"
    assert ControllerSpec.model_fields["reference_extension"].default == "quadratic"
    f.write_text("family: output_pd\nreference_extension: cubic\nsubsystems: {human: {}, prosthesis: {}}\n")
    with pytest.raises(ConfigError, match="reference_extension"):
        load_controller(f)


def test_a_late_touchdown_of_the_default_design_keeps_the_next_stance_in_its_cone():
    """The failure the option removes, on the 3D H2 design of sessions 35–36
    (results/biped3d-h2-from-exp, the default then): the robustness matrix's
    start of seed 3 (velocities off by 0.01 N(0, 1)) lifts the swing foot, which lands 4% of
    a step late. With the references' curvature carried past the end, the landing swing leg
    was driven 2–3 rad/s off and the next stance foot left the friction cone at once; along
    the tangent, the walk takes both steps."""
    from pathlib import Path

    from bipedctl.cli.study import Study
    from bipedctl.config.loader import config_path
    from bipedctl.sim.rigid import RigidSimulator

    ctrl = Path(__file__).resolve().parents[1] / "results" / "biped3d-h2-from-exp" / "controller.yaml"
    st = Study.open(config_path("studies", "biped3d-exp"), ctrl)
    assert st.layout.spec.reference_extension == "linear"
    orbit, n = st.orbit(), st.model.n
    x0 = orbit.x_star.copy()
    x0[n:] += 0.01 * np.random.default_rng(3).normal(size=n)  # as bipedctl.cli.robustness.cell_trial
    walks = {}
    for extension in ("linear", "quadratic"):
        layout = st.layout.with_options(reference_extension=extension)
        walks[extension] = RigidSimulator(st.model, orbit, layout, layout.xi0).run(x0, 2)
    assert not walks["linear"].fell and walks["linear"].steps == 2
    assert walks["quadratic"].fell and walks["quadratic"].steps == 1
    assert "friction cone" in walks["quadratic"].reason
