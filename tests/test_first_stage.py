"""A study's H2 stage after another's (``h2.first_stage``): `design h2` runs the named study's
H2 stage from the `--from` design into DIR/first-stage, then its own from that result, and
gives the same controller as the two stages run by hand; a missing study or a cycle is a
config error before anything is written."""

import json
from pathlib import Path

import pytest
import yaml
from specs import study_spec
from typer.testing import CliRunner

from bipedctl.cli.main import app

RESULTS = Path(__file__).resolve().parents[1] / "results"
START = RESULTS / "biped2d-exp"
BFGS = {"method": "bfgs", "bfgs_iterations": 3, "max_rho": 0.95}


def _write(path: Path, **changes) -> Path:
    path.write_text(yaml.safe_dump(study_spec("biped2d-exp") | changes))
    return path


def _h2(study: Path, start: Path, out: Path):
    return CliRunner().invoke(app, ["design", "h2", str(study), "--from", str(start), "--out", str(out)])


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """A touchdown-height stage, then an impact-state stage that names it."""
    root = tmp_path_factory.mktemp("chain")
    first = _write(root / "first.yaml", name="first", disturbance_channels="ground_height", output="state", h2=BFGS)
    main = _write(root / "main.yaml", name="main", disturbance_channels="impact_states",
                  h2=BFGS | {"first_stage": "first.yaml"})
    out = root / "out"
    res = _h2(main, START, out)
    assert res.exit_code == 0, res.output
    return root, first, main, out


def test_the_chain_is_the_two_stages_by_hand(chain):
    root, first, main, out = chain
    assert (out / "first-stage" / "controller.yaml").is_file()
    by_hand = root / "by-hand"
    assert _h2(first, START, by_hand / "first").exit_code == 0
    alone = _write(root / "alone.yaml", name="main", disturbance_channels="impact_states", h2=BFGS)
    assert _h2(alone, by_hand / "first", by_hand / "second").exit_code == 0
    assert (out / "first-stage" / "controller.yaml").read_text() == (by_hand / "first" / "controller.yaml").read_text()
    assert (out / "controller.yaml").read_text() == (by_hand / "second" / "controller.yaml").read_text()


def test_the_report_names_the_stage_it_started_from(chain):
    _, _, _, out = chain
    report = json.loads((out / "report.json").read_text())
    first = json.loads((out / "first-stage" / "report.json").read_text())
    assert report["first_stage"] == {"study": "first.yaml", "folder": "first-stage"}
    assert "first_stage" not in first
    # the second stage starts where the first ended: the same law and ξ, so the same stride map
    assert report["initial"]["spectral_radius"] == pytest.approx(first["final"]["spectral_radius"], rel=1e-12)
    assert report["initial"]["spectral_radius"] != pytest.approx(first["initial"]["spectral_radius"], rel=1e-6)
    assert first["study"] == "first" and report["study"] == "main"


def test_resume_keeps_a_finished_first_stage(chain):
    _, _, main, out = chain
    before = (out / "first-stage" / "report.json").read_text()
    res = CliRunner().invoke(app, ["design", "h2", str(main), "--from", str(START), "--out", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    assert "first stage first.yaml: done" in res.output
    assert (out / "first-stage" / "report.json").read_text() == before


@pytest.mark.parametrize(("first_stage", "message"), [("missing.yaml", "no study file"),
                                                       ("self.yaml", "a cycle")])
def test_bad_first_stage_is_a_config_error(tmp_path, first_stage, message):
    study = _write(tmp_path / "self.yaml", name="self", h2=BFGS | {"first_stage": first_stage})
    out = tmp_path / "out"
    res = _h2(study, START, out)
    assert res.exit_code == 2, res.output
    assert "h2.first_stage" in res.output and message in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_a_bad_later_stage_stops_the_chain_before_the_first_runs(tmp_path):
    """The second stage's robot file is missing: a config error before the first stage writes."""
    _write(tmp_path / "first.yaml", name="first", h2=BFGS)
    study = _write(tmp_path / "main.yaml", name="main", h2=BFGS | {"first_stage": "first.yaml"},
                   robot=str(tmp_path / "no-robot.yaml"))
    out = tmp_path / "out"
    res = _h2(study, START, out)
    assert res.exit_code == 2, res.output
    assert "no-robot.yaml" in res.output and "Traceback" not in res.output
    assert not out.exists()
