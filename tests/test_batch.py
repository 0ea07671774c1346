"""``bipedctl batch``: batch files on Dask (the shipped planar batch), resume, isolation of
failures, expectations, bad batch files, and the study-list shorthand."""

import json
import shutil

import pytest
import yaml
from test_pipeline_planar import STUDY
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.config.loader import CONFIG_ROOT

runner = CliRunner()
PLANAR = CONFIG_ROOT / "batches" / "planar.yaml"


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _comparable(summary):
    """The summary without timings and cache flags."""
    return [{k: v for k, v in row.items() if k not in ("seconds", "cached")} for row in summary["runs"]]


@pytest.fixture(scope="module")
def planar_batch(tmp_path_factory, orbit):
    """The shipped planar batch on the default LocalCluster (2 workers)."""
    out = tmp_path_factory.mktemp("batch") / "planar"
    res = runner.invoke(app, ["batch", str(PLANAR), "--out", str(out)])
    return out, res


def test_planar_batch_runs_designs_sweep_and_dependent_walks(planar_batch):
    out, res = planar_batch
    assert res.exit_code == 0, res.output
    rows = {r["name"]: r for r in _summary(out)["runs"]}
    assert list(rows) == ["exp-w0.1", "exp-w0.5", "h2", "stride", "walk-w0.1", "walk-w0.5"]
    assert all(r["status"] == "completed" and r["ok"] for r in rows.values())
    # the sweep reached the study: each exp design ran with its own w
    for w in (0.1, 0.5):
        rep = json.loads((out / f"exp-w{w}" / "report.json").read_text())
        assert rep["settings"]["w"] == w and rep["final"]["spectral_radius"] < 1
    # H2 started from the w = 0.1 design and each walk used its own design's controller
    h2 = json.loads((out / "h2" / "report.json").read_text())
    exp = json.loads((out / "exp-w0.1" / "report.json").read_text())
    assert h2["initial"]["h2_norm"] == pytest.approx(exp["final"]["h2_norm"], rel=1e-9)
    for w in (0.1, 0.5):
        walk = json.loads((out / f"walk-w{w}" / "summary.json").read_text())
        assert walk["controller"]["file"].endswith(f"exp-w{w}/controller.yaml")
        assert len(walk["monte_carlo"]["controller"]["trials"]) == 2
    assert rows["h2"]["expectations"][0]["held"] and rows["h2"]["result"]["iterations"] >= 1
    # stride feedback started from the H2 design's controller and wrote its M
    stride = yaml.safe_load((out / "stride" / "controller.yaml").read_text())
    assert stride["stride_feedback"] and stride["subsystems"]["human"]["phases"]["R"]["H"] == \
        yaml.safe_load((out / "h2" / "controller.yaml").read_text())["subsystems"]["human"]["phases"]["R"]["H"]
    assert rows["stride"]["result"]["h2_norm.final"] < rows["stride"]["result"]["h2_norm.initial"]
    assert "| exp-w0.1 | design exp | completed |" in (out / "summary.md").read_text()


def test_one_worker_gives_the_same_summary_and_a_rerun_is_all_cached(planar_batch, tmp_path):
    out, _ = planar_batch
    one = tmp_path / "one"
    res = runner.invoke(app, ["batch", str(PLANAR), "--out", str(one), "--workers", "1"])
    assert res.exit_code == 0, res.output
    a, b = _comparable(_summary(out)), _comparable(_summary(one))
    for row in a + b:
        row.pop("folder")
        for e in row["expectations"]:
            assert e["held"]
    assert a == b
    res = runner.invoke(app, ["batch", str(PLANAR), "--out", str(one)])
    assert res.exit_code == 0 and all(r["cached"] for r in _summary(one)["runs"])


def test_a_killed_batch_resumes_without_redoing_completed_runs(planar_batch, tmp_path):
    out, _ = planar_batch
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "walk-w0.5" / "run.json").unlink()  # killed while this run was going
    res = runner.invoke(app, ["batch", str(PLANAR), "--out", str(copy)])
    assert res.exit_code == 0, res.output
    cached = {r["name"]: r["cached"] for r in _summary(copy)["runs"]}
    assert cached == {"exp-w0.1": True, "exp-w0.5": True, "h2": True, "stride": True, "walk-w0.1": True,
                      "walk-w0.5": False}


def test_monte_carlo_through_the_batch_matches_simulate_trials(planar_batch, tmp_path):
    out, _ = planar_batch
    direct = tmp_path / "direct"
    opts = next(r for r in yaml.safe_load(PLANAR.read_text())["runs"] if r["name"] == "walk")["options"]
    res = runner.invoke(app, ["simulate", str(STUDY), "--controller", str(out / "exp-w0.5" / "controller.yaml"),
                              "--steps", str(opts["steps"]), "--trials", str(opts["trials"]),
                              "--perturb", str(opts["perturb"]), "--out", str(direct)])
    assert res.exit_code == 0, res.output
    via_batch = json.loads((out / "walk-w0.5" / "summary.json").read_text())["monte_carlo"]
    alone = json.loads((direct / "summary.json").read_text())["monte_carlo"]
    assert via_batch == alone


def _write_batch(path, runs):
    path.write_text(yaml.safe_dump({"runs": runs}, sort_keys=False))
    return path


def test_failures_are_isolated_and_unmet_expectations_exit_1(tmp_path, cache):
    bad_ctrl = tmp_path / "bad-controller.yaml"
    bad_ctrl.write_text("family: output_pd\nkp: -1\nsubsystems: {}\n")
    f = _write_batch(tmp_path / "b.yaml", [
        {"name": "broken", "command": "analyze", "study": str(STUDY), "controller": str(bad_ctrl)},
        {"name": "fine", "command": "analyze", "study": str(STUDY), "expect": ["initial.spectral_radius < 1e-3"]},
    ])
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", str(f), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 1, res.output
    rows = {r["name"]: r for r in _summary(out)["runs"]}
    assert rows["broken"]["status"] == "failed" and "bad input" in rows["broken"]["error"]
    assert rows["fine"]["status"] == "completed" and rows["fine"]["expectations"][0]["held"] is False
    assert rows["fine"]["expectations"][0]["value"] > 1  # the planar ρ(ξ⁰) is 15.7
    assert (out / "fine" / "eigenvalues.png").is_file()


def test_a_real_scheduler_address_runs_the_batch(tmp_path, cache):
    from distributed import LocalCluster

    f = _write_batch(tmp_path / "b.yaml", [{"name": "a", "command": "analyze", "study": str(STUDY),
                                            "expect": ["initial.spectral_radius > 1"]}])
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        res = runner.invoke(app, ["batch", str(f), "--out", str(tmp_path / "out"), "--scheduler", address])
    assert res.exit_code == 0, res.output
    assert _summary(tmp_path / "out")["runs"][0]["ok"]


@pytest.mark.parametrize("runs, needle", [
    ([{"name": "a", "command": "design exp", "bogus": 1}], "bogus"),
    ([{"name": "a", "command": "design exp", "study": str(STUDY), "sweep": {"exp.ww": [1, 2]}}], "ww"),
    ([{"name": "a", "command": "design exp", "study": str(STUDY), "set": {"controller.kp": -3}}], "kp"),
    ([{"name": "a", "command": "simulate", "study": str(STUDY), "controller": "nope"}], "neither a run"),
    ([{"name": "a", "command": "simulate", "study": str(STUDY), "options": {"stepz": 3}}], "stepz"),
    ([{"name": "a", "command": "analyze", "study": str(STUDY), "expect": ["rho is small"]}], "path op number"),
    ([{"name": "a", "command": "design h2", "study": str(STUDY)}], "from"),
    ([{"name": "a", "command": "design stride", "study": str(STUDY)}], "from"),
    ([{"name": "e", "command": "design exp", "study": str(STUDY)},
      {"name": "a", "command": "design stride", "study": str(STUDY), "from": "e",
       "options": {"impact_correction": "lots"}}], "impact_correction"),
    ([{"name": "a", "command": "analyze", "study": str(STUDY), "from": "b"}], "only design h2 and design stride"),
    ([{"name": "a", "command": "design exp", "study": str(STUDY), "controller": "b"},
      {"name": "b", "command": "design exp", "study": str(STUDY), "controller": "a"}], "cycle"),
    ([{"name": "a", "command": "analyze"}, {"name": "a", "command": "analyze"}], "two runs"),
    ([{"name": "a", "command": "design exp", "study": str(STUDY), "sweep": {"exp.w": [0.1, 0.5]}},
      {"name": "b", "command": "design exp", "study": str(STUDY), "sweep": {"exp.max_iter": [2, 3]}},
      {"name": "c", "command": "robustness", "study": str(STUDY), "controller": "a", "compare": ["b"]}],
     "runs of 2 sweeps"),
])
def test_a_bad_batch_file_exits_2_and_writes_nothing(tmp_path, runs, needle):
    f = _write_batch(tmp_path / "b.yaml", runs)
    out = tmp_path / "out"
    res = runner.invoke(app, ["batch", str(f), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert needle in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_malformed_yaml_exits_2(tmp_path):
    f = tmp_path / "b.yaml"
    f.write_text("runs: [name: a\n")
    res = runner.invoke(app, ["batch", str(f), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "invalid YAML" in res.output and not (tmp_path / "out").exists()


def test_study_list_shorthand_designs_every_study(cache, tmp_path):
    out = tmp_path / "batch"
    res = runner.invoke(app, ["batch", str(STUDY), "--h2", "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    rows = _summary(out)["runs"]
    assert [(r["name"], r["command"]) for r in rows] == [("biped2d-exp-exp", "design exp"),
                                                          ("biped2d-exp-h2", "design h2")]
    assert rows[0]["result"]["status"] == "converged" and rows[0]["result"]["final.spectral_radius"] < 1
    assert rows[1]["result"]["final.h2_norm"] < rows[0]["result"]["final.h2_norm"]
    for r in rows:
        assert (out / r["name"] / "controller.yaml").is_file()


def test_study_list_rejects_bad_input_before_any_work(tmp_path):
    bad = tmp_path / "study.yaml"
    bad.write_text("name: x\nrobot: r.yaml\ngait: g.yaml\ncontroller: c.yaml\nbogus: 1\n")
    out = tmp_path / "batch"
    res = runner.invoke(app, ["batch", str(STUDY), str(bad), "--out", str(out)])
    assert res.exit_code == 2 and "bogus" in res.output and "Traceback" not in res.output
    assert not out.exists()
    res = runner.invoke(app, ["batch", str(STUDY), str(STUDY), "--out", str(out)])
    assert res.exit_code == 2 and "two studies" in res.output and not out.exists()


def test_run_logs_are_per_thread(tmp_path):
    """A worker runs a run and, in other threads, the trials it hands to the cluster: each
    thread's console output goes to its own run's log, never to a closed one."""
    import threading

    from bipedctl.batch.execute import _logged
    from bipedctl.cli.common import console

    inside, release = threading.Event(), threading.Event()

    def run_b():
        with _logged(tmp_path / "b.txt"):
            inside.set()
            release.wait(5)
            console.print("from b")

    t = threading.Thread(target=run_b)
    with _logged(tmp_path / "a.txt"):
        t.start()
        inside.wait(5)
        console.print("from a")
    release.set()  # run a has closed its log; b prints after that
    t.join(5)
    assert (tmp_path / "a.txt").read_text().strip() == "from a"
    assert (tmp_path / "b.txt").read_text().strip() == "from b"


def test_plan_orders_runs_by_their_references_to_sweep_points():
    """A run may name one point of a swept run (exp-w0.1) and come first in the file."""
    from bipedctl.batch.plan import plan
    from bipedctl.config.batch import BatchSpec

    spec = BatchSpec.model_validate({"study": str(STUDY), "runs": [
        {"name": "h2", "command": "design h2", "from": "exp-w0.1"},
        {"name": "walk", "command": "simulate", "controller": "exp"},
        {"name": "exp", "command": "design exp", "sweep": {"exp.w": [0.1, 0.5]}}]})
    runs = plan(spec, STUDY.parent, "b")
    assert [(r.name, r.needs) for r in runs] == [
        ("exp-w0.1", []), ("exp-w0.5", []), ("h2", ["exp-w0.1"]),
        ("walk-w0.1", ["exp-w0.1"]), ("walk-w0.5", ["exp-w0.5"])]
    assert runs[0].inputs["study"]["exp"]["w"] == 0.1 and runs[1].inputs["study"]["exp"]["w"] == 0.5
    assert len({r.key for r in runs}) == len(runs)


def test_after_a_run_log_the_console_writes_to_the_current_stdout(tmp_path, capsys):
    """The per-thread router falls back to sys.stdout as it is at write time: a test runner
    (or CliRunner) that swaps stdout after a batch still sees the console's output."""
    from bipedctl.batch.execute import _logged
    from bipedctl.cli.common import console

    with _logged(tmp_path / "a.txt"):
        console.print("into the log")
    console.print("after the run")
    assert "after the run" in capsys.readouterr().out
    res = runner.invoke(app, ["schema", "study"])
    assert res.exit_code == 0 and "exp" in res.output


def test_runs_of_a_swept_design_inherit_its_overrides_and_expand_with_it():
    """An H2 design, a walk and a matrix of a gait sweep's designs run on each design's own gait
    (the overrides of the design they name), and a run naming both the swept exp and the H2
    runs expanded from it expands once over their common points."""
    from bipedctl.batch.plan import plan
    from bipedctl.config.batch import BatchSpec

    spec = BatchSpec.model_validate({"study": str(STUDY), "runs": [
        {"name": "exp", "command": "design exp", "sweep": {"gait.step_length": [0.3, 0.35]}},
        {"name": "h2", "command": "design h2", "from": "exp"},
        {"name": "one", "command": "design h2", "from": "exp-step_length0.35", "set": {"h2.w": 0.2}},
        {"name": "rob", "command": "robustness", "controller": "exp", "compare": ["h2"]}]})
    runs = {r.name: r for r in plan(spec, STUDY.parent, "b")}
    assert list(runs) == ["exp-step_length0.3", "exp-step_length0.35", "h2-step_length0.3",
                          "h2-step_length0.35", "one", "rob-step_length0.3", "rob-step_length0.35"]
    for length in (0.3, 0.35):
        for name in ("exp", "h2", "rob"):
            assert runs[f"{name}-step_length{length}"].inputs["gait"]["step_length"] == length
        rob = runs[f"rob-step_length{length}"]
        assert rob.refs["controller_run"] == f"exp-step_length{length}"
        assert rob.refs["compare_runs"] == [f"h2-step_length{length}"]
    assert runs["one"].inputs["gait"]["step_length"] == 0.35 and runs["one"].inputs["study"]["h2"]["w"] == 0.2
    assert runs["one"].overrides == {"gait.step_length": 0.35, "h2.w": 0.2}


@pytest.mark.parametrize("path", sorted((CONFIG_ROOT / "batches").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_batch_plans(path):
    """Each shipped batch file validates and plans (its study, gaits and grids resolve; its
    runs' references and sweeps expand) without running anything."""
    from bipedctl.batch.plan import load_batch

    runs, _ = load_batch(path)
    assert runs and len({r.name for r in runs}) == len(runs)
