"""More terms in Problem 2's H2 objective (StudySpec.h2_terms): each term is its own
channels → output on the same stride map, stacked with the study's own term, so that
‖T‖² = ‖T_study‖² + Σ_j w_j² ‖T_j‖² at one ρ; and the terms' config errors."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from specs import assert_bad_study, study_spec

from bipedctl.bmi import h2_norm, spectral_radius
from bipedctl.bmi.direct import h2_squared_gradient
from bipedctl.bmi.plants import MatrixPlant, StackedPlant

RESULTS = Path(__file__).resolve().parents[1] / "results"
TERM = {"disturbance_channels": "ground_height", "output": "state", "weight": 0.5}


def test_weighted_stack_sums_the_weighted_h2_norms_and_their_gradients(rng):
    a = MatrixPlant.random(6, 8, rho=0.8, seed=1)
    b = MatrixPlant.random(5, 8, rho=0.7, nd=2, seed=2)
    xi = 0.05 * rng.normal(size=8)
    stack = StackedPlant([a, b], ["a", "b"], [1.0, 0.3])
    lin = stack(xi)
    la, lb = a(xi), b(xi)
    assert spectral_radius(lin.A) == pytest.approx(max(spectral_radius(la.A), spectral_radius(lb.A)), rel=1e-12)
    ja, ga = h2_squared_gradient(la)
    jb, gb = h2_squared_gradient(lb)
    j, g = h2_squared_gradient(lin)
    assert j == pytest.approx(ja + 0.09 * jb, rel=1e-9)
    np.testing.assert_allclose(g, ga + 0.09 * gb, rtol=1e-8, atol=1e-10 * np.abs(g).max())
    # the weight scales B alone: a weight on C or A would change ρ or the gradient's split
    unweighted = StackedPlant([a, b], ["a", "b"])(xi)
    np.testing.assert_array_equal(lin.A, unweighted.A)
    np.testing.assert_array_equal(lin.C, unweighted.C)
    for j, single in enumerate((la, lb)):  # each model's own block, whatever the sizes before it
        np.testing.assert_array_equal(stack.model_block(lin.A, j), single.A)


def _study_with_terms(tmp_path, **changes):
    from bipedctl.cli.study import Study

    path = tmp_path / "terms.yaml"
    path.write_text(yaml.safe_dump(study_spec("biped2d-exp") | {"disturbance_channels": "impact_states",
                                                               "h2_terms": [TERM]} | changes))
    return path, Study.open(path, RESULTS / "biped2d-exp" / "controller.yaml")


def test_study_terms_stack_plants_built_alone(tmp_path, orbit):
    """The H2 stage's plant is the study's own and the term's PoincarePlant, one ξ; the exp
    stage's is the study's alone."""
    from bipedctl.poincare import PoincarePlant

    _, st = _study_with_terms(tmp_path)
    plant, pools = st.design_plant(orbit, "h2")
    assert pools == [] and plant.names == ["impact_states→com_velocity", "ground_height→state"]
    xi = st.layout.xi0
    lin = plant(xi)
    own = PoincarePlant(st.model, orbit, st.layout, disturbances="impact_states")(xi)
    term = PoincarePlant(st.model, orbit, st.layout, output="state", disturbances="ground_height")(xi)
    assert spectral_radius(own.A) < 1
    assert h2_norm(lin.A, lin.B, lin.C) ** 2 == pytest.approx(
        h2_norm(own.A, own.B, own.C) ** 2 + 0.25 * h2_norm(term.A, term.B, term.C) ** 2, rel=1e-8)
    assert spectral_radius(lin.A) == pytest.approx(spectral_radius(own.A), rel=1e-9)
    exp_plant, _ = st.design_plant(orbit, "exp")
    assert isinstance(exp_plant, PoincarePlant)


def test_design_h2_with_terms_through_the_cli(tmp_path, orbit):
    """BFGS on the summed objective lowers it, and the report gives each term's H2 norm, whose
    weighted squares add up to the design's."""
    from typer.testing import CliRunner

    from bipedctl.cli.main import app

    path, _ = _study_with_terms(tmp_path, h2={"method": "bfgs", "bfgs_iterations": 4, "max_rho": 0.95})
    out = tmp_path / "h2"
    res = CliRunner().invoke(app, ["design", "h2", str(path), "--from", str(RESULTS / "biped2d-exp"),
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["final"]["h2_norm"] < rep["initial"]["h2_norm"]
    for stage in ("initial", "final"):
        own, term = rep["h2_terms"][stage].values()
        assert own["h2_norm"] ** 2 + 0.25 * term["h2_norm"] ** 2 == pytest.approx(rep[stage]["h2_norm"] ** 2, rel=1e-8)
    assert "design_models" not in rep
    eig = [tuple(e) for e in rep["final"]["eigenvalues"]]
    assert len(set(eig)) == len(eig)  # the stride map's spectrum once, not once per term


@pytest.mark.parametrize(("changes", "where"), [
    ({"h2_terms": [TERM | {"weight": -1.0}]}, "weight"),
    ({"h2_terms": [TERM | {"gain": 1.0}]}, "gain"),
    ({"h2_terms": [TERM | {"output": "torques"}]}, "output"),
    ({"h2_terms": [{"output": "state"}]}, "disturbance_channels"),
    ({"h2_terms": [TERM], "persistent_disturbance": {"weight": 1.0}}, "h2_terms"),
    ({"h2_terms": [TERM], "h2": {"matched_channels": True},
      "design_models": [{"name": "soft", "model": "compliant"}]}, "h2_terms"),
])
def test_bad_terms_are_config_errors(tmp_path, changes, where):
    assert_bad_study(tmp_path, changes, where, base="biped2d-exp")
