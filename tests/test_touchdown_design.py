"""The H2 stage on the touchdown heights end to end on the 3D biped in reduced form, in the
shipped touchdown study (configs/studies/biped3d-touchdown.yaml, the guarded law) and in the
default study's former H2 stage (configs/studies/biped3d-h2-touchdown.yaml, the paper's law):
from the study's shipped exp design, with fewer BFGS iterations, it lowers the H2 norm from
the touchdown heights to the state and keeps ρ under its cap; the report's figures are the
model's own (a Lyapunov solve, the eigenvalues). And the default study's H2 stage, the
schedule put in the exp design's law and two terms, end to end in reduced form."""

import json
from pathlib import Path

import pytest
import yaml
from specs import study_spec
from typer.testing import CliRunner

from bipedctl.bmi.linear import h2_norm, spectral_radius
from bipedctl.cli.main import app
from bipedctl.cli.study import Study

RESULTS = Path(__file__).parents[1] / "results"


@pytest.mark.parametrize(("name", "start"), [("biped3d-touchdown", "biped3d-touchdown-exp"),
                                           ("biped3d-h2-touchdown", "biped3d-exp")])
def test_touchdown_h2_stage_from_the_shipped_exp_design(tmp_path, cache, name, start):
    spec = study_spec(name)
    cap = spec["h2"]["max_rho"]  # 0.35 (touchdown), 0.65 (default)
    spec["h2"]["bfgs_iterations"] = 4
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(spec))
    out = tmp_path / "h2"
    res = CliRunner().invoke(app, ["design", "h2", str(study), "--from", str(RESULTS / start), "--out", str(out)])
    assert res.exit_code in (0, 1), res.output  # 1: not converged within the 4 iterations
    rep = json.loads((out / "report.json").read_text())
    st = Study.open(study, out / "controller.yaml")
    lin = st.plant(st.orbit())(st.layout.xi0)
    assert lin.B.shape[1] == 2  # d = the two touchdown heights of a stride
    assert lin.C.shape == (2 * st.model.n, lin.n)  # c = the whole state x − x*
    h2, rho = h2_norm(lin.A, lin.B, lin.C), spectral_radius(lin.A)
    assert abs(h2 - rep["final"]["h2_norm"]) <= 1e-6 * h2
    assert abs(rho - rep["final"]["spectral_radius"]) <= 1e-9
    assert rho <= cap + 1e-9
    assert h2 < 0.8 * rep["initial"]["h2_norm"]  # at the exp designs: 153.4 (touchdown), 730.8 (default exp)


def test_default_h2_stage_puts_the_schedule_in_and_sums_its_terms(tmp_path, cache):
    """The default study's two H2 stages from the shipped exp design (4 BFGS iterations each):
    the touchdown-height stage (h2.first_stage) into DIR/first-stage, then from its ξ under the
    scheduled law (ρ 0.782 at the full first stage, against the plain law's 0.650) the two
    terms. It writes a controller with the schedule, keeps ρ under the cap, and its two terms'
    weighted squares add up to the report's H2²; the first term's plant is the contact-margin
    output of the impact-state channels."""
    from bipedctl.control.layout import load_controller

    spec = study_spec("biped3d-exp")
    first = study_spec(Path(spec["h2"]["first_stage"]).stem)
    assert first["disturbance_channels"] == "ground_height" and first["output"] == "state"
    first["h2"]["bfgs_iterations"] = spec["h2"]["bfgs_iterations"] = 4
    (tmp_path / "first.yaml").write_text(yaml.safe_dump(first))
    spec["h2"]["first_stage"] = "first.yaml"
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(spec))
    out = tmp_path / "h2"
    res = CliRunner().invoke(app, ["design", "h2", str(study), "--from", str(RESULTS / "biped3d-exp"),
                                   "--out", str(out)])
    assert res.exit_code in (0, 1), res.output
    rep = json.loads((out / "report.json").read_text())
    stage = json.loads((out / "first-stage" / "report.json").read_text())
    assert rep["first_stage"]["study"] == "first.yaml"
    # the first stage's ξ under the scheduled law: another map than the first stage's own
    assert rep["initial"]["spectral_radius"] > stage["final"]["spectral_radius"] + 0.05
    assert load_controller(out / "controller.yaml").rate_gain_schedule is not None
    assert rep["final"]["spectral_radius"] <= spec["h2"]["max_rho"] + 1e-9
    weight = spec["h2_terms"][0]["weight"]
    for stage in ("initial", "final"):
        own, term = rep["h2_terms"][stage].values()
        assert own["h2_norm"] ** 2 + weight ** 2 * term["h2_norm"] ** 2 == pytest.approx(
            rep[stage]["h2_norm"] ** 2, rel=1e-8)
    assert rep["final"]["h2_norm"] < 0.97 * rep["initial"]["h2_norm"]  # 276 → 262 in 4 iterations
    st = Study.open(study, out / "controller.yaml")
    plant = st.plant(st.orbit())
    lin = plant(st.layout.xi0)
    assert plant.output == "contact_margins" and lin.B.shape[1] == 2 * 2 * st.model.n  # both impacts' states
    assert abs(h2_norm(lin.A, lin.B, lin.C) - rep["h2_terms"]["final"]["impact_states→contact_margins"]["h2_norm"]) \
        < 0.2 * h2_norm(lin.A, lin.B, lin.C)  # rows re-taken at the final ξ: close to the design's frozen ones
