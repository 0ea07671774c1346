"""The robustness matrix on the planar robot (a reduced grid), the model-error sampler, and
bad grid files."""

import json

import numpy as np
import pytest
from test_pipeline_planar import STUDY
from typer.testing import CliRunner

from bipedctl.cli.main import app
from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.config.robustness import load_grid
from bipedctl.control.layout import controller_yaml
from bipedctl.model import load_robot
from bipedctl.model.mismatch import perturbed_robot

runner = CliRunner()

GRID = """trials: 2
steps: 6
cells:
  - {name: rigid-d1e-3, model: rigid, disturbance: 1.0e-3}
  - {name: compliant-k1e8, model: compliant, contact: {stiffness: 1.0e8}}
  - {name: mujoco-4ms, model: mujoco, contact: {time_constant: 0.004}}
  - {name: mass-5pct, model: rigid, mass_error: 0.05}
  - {name: saturation, model: rigid, torque_limit: gait}
  - {name: stairs+2mm, model: rigid, ground_step: 0.002, ground_roughness: 0.001}
"""


def test_matrix_on_the_planar_design(tmp_path, planar_design):
    """Two columns (one controller twice under another name), six cells, two seeds each:
    every cell summarized with its trials, same seeds in both columns."""
    pytest.importorskip("mujoco")
    design = planar_design(0.4, 15)
    ctrl = tmp_path / "planar-design" / "controller.yaml"
    ctrl.parent.mkdir()
    ctrl.write_text(controller_yaml(Study.open(STUDY).layout, design.xi))
    twin = tmp_path / "twin.yaml"
    twin.write_text(ctrl.read_text())
    grid = tmp_path / "grid.yaml"
    grid.write_text(GRID)
    out = tmp_path / "rob"
    res = runner.invoke(app, ["robustness", str(STUDY), "--controller", str(ctrl), "--compare", str(twin),
                              "--grid", str(grid), "--workers", "2", "--max-fall-rate", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "robustness.json").read_text())
    assert list(rep["controllers"]) == ["planar-design", "twin"]
    assert list(rep["cells"]) == ["rigid-d1e-3", "compliant-k1e8", "mujoco-4ms", "mass-5pct", "saturation",
                                  "stairs+2mm"]
    for name, row in rep["cells"].items():
        a, b = row["planar-design"], row["twin"]
        assert a["trials"] == 2 and [t["seed"] for t in a["runs"]] == [0, 1]
        same = [{k: v for k, v in t.items() if k != "seconds"} for t in a["runs"]]
        assert same == [{k: v for k, v in t.items() if k != "seconds"} for t in b["runs"]], name  # same seeds
        assert 0 <= a["fall_rate"] <= 1 and a["mean_steps"] <= 6
    assert rep["cells"]["compliant-k1e8"]["planar-design"]["parameters"]["contact"] == {"stiffness": 1e8}
    assert (out / "robustness.png").stat().st_size > 1000 and rep["wall_seconds"] > 0
    # the same run with the default threshold (0) exits 1 exactly when some cell fell
    fell = any(row[c]["fall_rate"] > 0 for row in rep["cells"].values() for c in row)
    res = runner.invoke(app, ["robustness", str(STUDY), "--controller", str(ctrl), "--grid", str(grid),
                              "--trials", "1", "--cells", "saturation, rigid-d1e-3", "--out", str(tmp_path / "rob1")])
    rep1 = json.loads((tmp_path / "rob1" / "robustness.json").read_text())
    assert list(rep1["cells"]) == ["rigid-d1e-3", "saturation"]  # the chosen cells, in the grid's order
    for name in rep1["cells"]:  # the same seed 0 walk as in the full matrix
        one = {k: v for k, v in rep1["cells"][name]["planar-design"]["runs"][0].items() if k != "seconds"}
        assert one == {k: v for k, v in rep["cells"][name]["planar-design"]["runs"][0].items() if k != "seconds"}
    fell1 = any(row[c]["fall_rate"] > 0 for row in rep1["cells"].values() for c in row)
    assert res.exit_code == (1 if fell1 else 0)
    assert fell or not fell1


def test_model_error_scales_every_link_within_bounds(rng):
    spec = load_robot(config_path("robots", "biped3d"))
    pert = perturbed_robot(spec, 0.1, rng)
    for a, b in zip(spec.links, pert.links, strict=True):
        assert 0.9 <= b.mass / a.mass <= 1.1
        ratio = np.array(b.inertia)[np.nonzero(a.inertia)] / np.array(a.inertia)[np.nonzero(a.inertia)]
        assert np.allclose(ratio, ratio[0]) and 0.9 <= ratio[0] <= 1.1
    assert any(b.mass != a.mass for a, b in zip(spec.links, pert.links, strict=True))


def test_uneven_ground_heights():
    """ground_step alone: every touchdown that much higher; with roughness, footholds at
    N(0, σ²): the touchdowns are their differences, so they sum to the last minus the first."""
    from bipedctl.config.robustness import Cell

    rng = np.random.default_rng(0)
    assert Cell(name="flat", model="rigid").ground(5, rng) is None
    np.testing.assert_array_equal(Cell(name="s", model="rigid", ground_step=0.002).ground(5, rng), 0.002)
    rough = Cell(name="r", model="rigid", ground_roughness=0.01).ground(20000, np.random.default_rng(1))
    assert rough.shape == (20000,) and abs(rough.mean()) < 1e-3
    assert np.std(rough) == pytest.approx(0.01 * np.sqrt(2), rel=0.03)  # a difference of two footholds
    assert np.corrcoef(rough[:-1], rough[1:])[0, 1] == pytest.approx(-0.5, abs=0.03)


def test_default_grid_is_the_issues():
    g = load_grid(None)
    assert g.trials == 10 and g.steps == 100 and g.perturb == 0.01
    models = [c.model for c in g.cells]
    # the issue's 5 MuJoCo contacts, a near-rigid one (1 mm feet) beside them, and near-rigid
    # MuJoCo under the rigid cells' σ = 1e-2, ±10% masses, −2 mm stairs and 1 mm footholds
    assert models.count("compliant") == 7 and models.count("mujoco") == 10
    near_rigid = [c for c in g.cells if c.model == "mujoco" and c.contact.get("foot_radius") == 0.001]
    rigid_checks = {(c.disturbance, c.mass_error, c.ground_step, c.ground_roughness)
                    for c in near_rigid if c.contact.get("friction") == 0.6}
    assert rigid_checks == {(1e-2, 0.0, 0.0, 0.0), (0.0, 0.1, 0.0, 0.0), (0.0, 0.0, -0.002, 0.0),
                            (0.0, 0.0, 0.0, 0.001)}


@pytest.mark.parametrize("name", sorted(p.stem for p in config_path("robustness", "default").parent.glob("*.yaml")))
def test_shipped_grids_load(name):
    """Every grid shipped in configs/robustness is valid, its cells named uniquely."""
    g = load_grid(config_path("robustness", name))
    assert g.cells and len({c.name for c in g.cells}) == len(g.cells)


def test_the_gait_screen_is_cells_of_the_default_grid():
    """The gait screen's cells are the default grid's cells of the same names, unchanged."""
    default = {c.name: c for c in load_grid(config_path("robustness", "default")).cells}
    for c in load_grid(config_path("robustness", "gait-screen")).cells:
        assert c == default[c.name]


@pytest.mark.parametrize("text, key", [
    ("cells: []\n", "cells"),
    ("cells:\n  - {name: a, model: soft}\n", "cells[0].model"),
    ("cells:\n  - {name: a, model: rigid, contact: {stiffness: 1}}\n", "no contact parameters"),
    ("cells:\n  - {name: a, model: compliant, contact: {stifness: 1.0e6}}\n", "cells[0].contact.stifness"),
    ("cells:\n  - {name: a, model: mujoco, contact: {time_constant: -1}}\n", "cells[0].contact.time_constant"),
    ("cells:\n  - {name: a, model: rigid}\n  - {name: a, model: rigid}\n", "duplicate cell name"),
    ("cells:\n  - {name: a, model: compliant, ground_step: 0.002}\n", "uneven ground is a rigid or MuJoCo condition"),
    ("cells:\n  - {name: a, model: rigid, ground_roughness: -0.001}\n", "cells[0].ground_roughness"),
    ("trials: 0\ncells:\n  - {name: a, model: rigid}\n", "trials"),
    ("trial_seconds: 0\ncells:\n  - {name: a, model: rigid}\n", "trial_seconds"),
    ("cells: [\n", "invalid YAML"),
])
def test_bad_grid_exits_2_and_writes_nothing(tmp_path, text, key):
    grid = tmp_path / "grid.yaml"
    grid.write_text(text)
    out = tmp_path / "out"
    res = runner.invoke(app, ["robustness", str(STUDY), "--grid", str(grid), "--out", str(out)])
    assert res.exit_code == 2 and key in res.output, res.output
    assert "Traceback" not in res.output and not out.exists()


def test_unknown_cells_exit_2_and_write_nothing(tmp_path):
    out = tmp_path / "out"
    res = runner.invoke(app, ["robustness", str(STUDY), "--cells", "rigid-d1e-3,moon-gravity", "--out", str(out)])
    assert res.exit_code == 2 and "--cells" in res.output and "moon-gravity" in res.output, res.output
    assert "Traceback" not in res.output and not out.exists()


@pytest.mark.parametrize("model", ["rigid", "compliant", "mujoco"])
def test_mismatch_cells_run_the_designs_law_on_the_perturbed_robot(tmp_path, orbit, model, rng):
    """The ±10% cells simulate the perturbed robot with the design's own law in every
    simulator: the contact guard's ground force comes from the design's model, so the law
    equals the nominal simulator's and differs from one built on the perturbed robot (at a
    state off the orbit where the guard acts)."""
    import yaml
    from specs import study_spec

    from bipedctl.cli.simulate import make_simulator
    from bipedctl.model import build_model
    from bipedctl.sim.law import PhaseLaw

    if model == "mujoco":
        pytest.importorskip("mujoco")
    ctl = yaml.safe_load(config_path("controllers", "biped2d").read_text())
    ctl["contact_guard"] = {"normal_force": 0.1, "friction": 0.5}
    (tmp_path / "ctl.yaml").write_text(yaml.safe_dump(ctl))
    spec = study_spec("biped2d-exp") | {"controller": str(tmp_path / "ctl.yaml")}
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(spec))
    st = Study.open(tmp_path / "study.yaml")  # the planar study with the guard: the same orbit
    robot = build_model(perturbed_robot(st.model.spec, 0.1, rng))
    contact = load_grid(None).cells[0].contact_spec() if model == "rigid" else None
    nominal = make_simulator(st, orbit, st.layout.xi0, model, contact)
    mismatch = make_simulator(st, orbit, st.layout.xi0, model, contact, robot=robot)
    assert mismatch.model is robot

    def law(sim, s):
        f = sim.laws[s]
        return getattr(f, "fn", f)

    for s in ("R", "L"):
        start = orbit.phase(s).nodes[:, 0]
        x = orbit.phase(s).nodes[:, 7].copy()
        x[st.model.n:] += 2.0  # far off the orbit: the guard changes the torques
        own = PhaseLaw(robot, orbit, st.layout, s, st.layout.xi0).fn
        if model == "mujoco":  # the laws are buffered: call them as the simulator does
            u, u0 = mismatch.laws[s](x, start)[0], nominal.laws[s](x, start)[0]
        else:
            u, u0 = (np.array(law(sim, s)(x, start)).ravel() for sim in (mismatch, nominal))
        np.testing.assert_array_equal(u, u0)
        assert np.abs(u - np.array(own(x, start)).ravel()).max() > 1e-6


@pytest.mark.parametrize("model", ["rigid", "compliant", "mujoco"])
def test_a_walk_past_its_wall_clock_limit_stops_unfinished(study, orbit, model):
    """With no time left a walk stops at its first check, counted against its cell as
    unfinished; without a limit the same walk goes on."""
    from bipedctl.cli.robustness import summarize
    from bipedctl.cli.simulate import make_simulator
    from bipedctl.config.robustness import Cell
    from bipedctl.sim.switching import TIMED_OUT

    if model == "mujoco":
        pytest.importorskip("mujoco")
    cell = Cell(name="c", model=model)
    sim = make_simulator(study, orbit, study.layout.xi0, model, cell.contact_spec())
    stopped = sim.run(None, 4, time_limit=1e-9)
    assert stopped.reason == TIMED_OUT and stopped.fell and stopped.steps <= 1  # the start is a touchdown
    walked = sim.run(None, 2)
    assert walked.steps == 2 and walked.reason == "completed"
    runs = [{"seed": 0, "fell": True, "reason": TIMED_OUT, "steps": 0, "mean_com_velocity_deviation": 0.0},
            {"seed": 1, "fell": False, "reason": "completed", "steps": 4, "mean_com_velocity_deviation": 0.0}]
    row = summarize(cell, runs)
    assert row["unfinished"] == 1 and row["fall_rate"] == 0.5 and row["fall_reasons"] == {TIMED_OUT: 1}


def test_a_study_edited_during_the_run_does_not_stop_the_report(tmp_path, monkeypatch):
    """The matrix reads its study once: an edit while the walks run (here a key the running
    code does not know) neither stops the report nor changes the inputs' hashes it records."""
    from pathlib import Path

    import yaml
    from specs import study_spec

    import bipedctl.cli.robustness as rob
    from bipedctl.config.loader import spec_hash

    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(study_spec("biped2d-exp")))
    before = spec_hash(study)
    walks = rob.run_matrix

    def edited_midway(*args, **kw):
        matrix = walks(*args, **kw)
        study.write_text(study.read_text() + "not_a_key: 1\n")
        return matrix

    monkeypatch.setattr(rob, "run_matrix", edited_midway)
    grid = tmp_path / "grid.yaml"
    grid.write_text("trials: 1\nsteps: 3\ncells:\n  - {name: rigid, model: rigid}\n")
    out = tmp_path / "rob"
    ctrl = Path(__file__).resolve().parents[1] / "results" / "biped2d-exp" / "controller.yaml"
    res = runner.invoke(app, ["robustness", str(study), "--controller", str(ctrl), "--grid", str(grid),
                              "--workers", "1", "--max-fall-rate", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "robustness.json").read_text())["provenance"]["inputs"]["study"] == before
