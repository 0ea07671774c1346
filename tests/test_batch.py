"""``bipedctl batch`` on the planar studies: one folder per design and one summary."""

import json

from test_pipeline_planar import STUDY
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import config_path

runner = CliRunner()


def test_batch_runs_every_study_and_summarizes(cache, tmp_path):
    sf = config_path("studies", "biped2d-state-feedback")
    out = tmp_path / "batch"
    res = runner.invoke(app, ["batch", str(STUDY), str(sf), "--h2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rows = json.loads((out / "summary.json").read_text())["designs"]
    assert [(r["study"], r["kind"]) for r in rows] == [
        ("biped2d-exp", "exp"), ("biped2d-exp", "h2"), ("biped2d-state-feedback", "exp"),
        ("biped2d-state-feedback", "h2")]
    assert [r["status"] for r in rows if r["kind"] == "exp"] == ["converged"] * 2
    assert all(r["status"] in ("converged", "max_iterations") for r in rows)  # H2 may stop at its cap
    assert rows[0]["spectral_radius"] < 1 and rows[1]["h2_norm"] < rows[0]["h2_norm"]
    for r in rows:
        assert (out / f"{r['study']}-{r['kind']}" / "controller.yaml").is_file()


def test_batch_rejects_bad_input_before_any_work(tmp_path):
    bad = tmp_path / "study.yaml"
    bad.write_text("name: x\nrobot: r.yaml\ngait: g.yaml\ncontroller: c.yaml\nbogus: 1\n")
    out = tmp_path / "batch"
    res = runner.invoke(app, ["batch", str(STUDY), str(bad), "--out", str(out)])
    assert res.exit_code == 2 and "bogus" in res.output and "Traceback" not in res.output
    assert not out.exists()
    res = runner.invoke(app, ["batch", str(STUDY), str(STUDY), "--out", str(out)])
    assert res.exit_code == 2 and "two studies" in res.output and not out.exists()
