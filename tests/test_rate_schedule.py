"""The rate-gain schedule (bipedctl/control/schedule.py) on the planar orbit: K_v lowered at the
start of each phase. The orbit stays invariant, the production map's Jacobians and
sensitivities are exact, the simulator's nonlinear law linearizes to the same map, and the
law's rate feedback is g₀ K_v at the phase start and K_v after the schedule's fraction."""

import numpy as np
import pytest
from specs import law_option_fixtures

from bipedctl.config.controller import ControllerSpec, RateGainSchedule
from bipedctl.config.errors import ConfigError
from bipedctl.control.layout import ControllerLayout, controller_yaml, load_controller
from bipedctl.control.schedule import rate_gain
from bipedctl.poincare import PoincarePlant
from bipedctl.sim.law import PhaseLaw

SCHEDULE = RateGainSchedule(start=0.3, fraction=0.3)


layout, plant = law_option_fixtures(rate_gain_schedule=SCHEDULE)


def test_gain_rises_from_its_start_to_one():
    s = np.linspace(-0.2, 1.2, 1401)
    g = rate_gain(s, SCHEDULE)
    assert g[0] == pytest.approx(0.3) and g[-1] == 1 and np.all(np.diff(g) >= -1e-15)
    assert rate_gain(0.3, SCHEDULE) == pytest.approx(1) and rate_gain(0.5, None) == 1


def test_orbit_invariant_and_jacobians_exact(plant, orbit, rng, check_law_option):
    check_law_option(plant, orbit, rng, ControllerLayout.build(plant.model, plant.layout.spec.model_copy(
        update={"rate_gain_schedule": None})))


def test_simulator_law_linearizes_to_the_production_map(plant, orbit, study, check_simulator_linearization):
    check_simulator_linearization(plant, orbit, study.model)


def test_rate_feedback_is_scaled_at_the_start_only(study, orbit, layout, rng):
    """At an orbit configuration with a rate error only, e = 0 and the feedback is −g K_v ė:
    g₀ of the plain law's at the phase start, all of it after the fraction."""
    plain = ControllerLayout.build(study.model, layout.spec.model_copy(update={"rate_gain_schedule": None}))
    xi = layout.xi0 + 0.3 * rng.normal(size=layout.xi0.shape)
    for s in ("R", "L"):
        law, ref = PhaseLaw(study.model, orbit, layout, s, xi), PhaseLaw(study.model, orbit, plain, s, xi)
        ff = PhaseLaw(study.model, orbit, layout, s, 0 * xi)
        nodes = orbit.phase(s).nodes
        start = nodes[:, 0].copy()
        start[study.model.n:] += 0.05 * rng.normal(size=study.model.n)  # a rate error at the start only
        late = nodes[:, -3].copy()
        late[study.model.n:] += 0.05 * rng.normal(size=study.model.n)
        for x, g in ((start, 0.3), (late, 1.0)):
            fb, fb_ref = (np.array(f.fn(x, nodes[:, 0])) - np.array(ff.fn(x, nodes[:, 0])) for f in (law, ref))
            np.testing.assert_allclose(fb, g * fb_ref, rtol=1e-6, atol=1e-9)


def test_schedule_round_trips_and_bad_values_are_config_errors(study, layout, tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(controller_yaml(layout, layout.xi0))
    assert load_controller(f).rate_gain_schedule == SCHEDULE
    for bad in ("{start: 0.0, fraction: 0.2}", "{start: 0.5, fraction: 1.5}", "{start: 0.5}"):
        f.write_text(f"family: output_pd\nrate_gain_schedule: {bad}\nsubsystems: {{human: {{}}, prosthesis: {{}}}}\n")
        with pytest.raises(ConfigError, match="rate_gain_schedule"):
            load_controller(f)
    assert ControllerSpec.model_fields["rate_gain_schedule"].default is None


def test_design_law_adds_the_schedule_to_a_designed_controller(tmp_path, study, orbit, planar_design):
    """`design law --from DIR` keeps ξ and writes the law with the schedule, and the report's ρ
    is that law's map's; half a schedule or no option is bad input (exit 2, nothing written)."""
    import json

    from typer.testing import CliRunner

    from bipedctl.bmi.linear import spectral_radius
    from bipedctl.cli.main import app

    src = tmp_path / "exp"
    src.mkdir()
    xi = planar_design(0.8, 10).xi
    (src / "controller.yaml").write_text(controller_yaml(study.layout, xi))
    study_file = str(study.paths["study"])
    out = tmp_path / "law"
    runner = CliRunner()
    r = runner.invoke(app, ["design", "law", study_file, "--from", str(src), "--out", str(out),
                            "--rate-gain-start", "0.8", "--rate-gain-fraction", "0.2"])
    assert r.exit_code == 0, r.output
    written = load_controller(out / "controller.yaml")
    gentle = RateGainSchedule(start=0.8, fraction=0.2)  # (0.3, 0.3) leaves this design unstable
    assert written.rate_gain_schedule == gentle
    layout = study.layout.with_options(rate_gain_schedule=gentle.model_dump())
    report = json.loads((out / "report.json").read_text())
    rho = spectral_radius(PoincarePlant(study.model, orbit, layout)(xi).A)
    assert report["new"]["spectral_radius"] == pytest.approx(rho, rel=1e-9)
    assert report["given"]["spectral_radius"] != pytest.approx(rho, rel=1e-3)
    for args in (["--rate-gain-start", "0.3"], []):
        bad = tmp_path / "bad"
        r = runner.invoke(app, ["design", "law", study_file, "--from", str(src), "--out", str(bad), *args])
        assert r.exit_code == 2 and "Traceback" not in r.output, r.output
        assert not bad.exists()


def test_h2_stage_designs_under_the_study_schedule(tmp_path, study, orbit, planar_design):
    """A study's ``h2.rate_gain_schedule`` is put in the starting design's law before the H2
    stage: the report's starting ρ is that law's map's at the start's ξ, and the written
    controller carries the schedule; a bad schedule is bad input (exit 2, nothing written)."""
    import json

    import yaml
    from specs import assert_bad_study, study_spec
    from typer.testing import CliRunner

    from bipedctl.bmi.linear import spectral_radius
    from bipedctl.cli.main import app

    src = tmp_path / "exp"
    src.mkdir()
    xi = planar_design(0.8, 10).xi
    (src / "controller.yaml").write_text(controller_yaml(study.layout, xi))
    gentle = {"start": 0.8, "fraction": 0.2}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_spec("biped2d-exp") | {"h2": {
        "method": "bfgs", "bfgs_iterations": 2, "max_rho": 0.95, "rate_gain_schedule": gentle}}))
    out = tmp_path / "h2"
    r = CliRunner().invoke(app, ["design", "h2", str(path), "--from", str(src), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert load_controller(out / "controller.yaml").rate_gain_schedule == RateGainSchedule(**gentle)
    report = json.loads((out / "report.json").read_text())
    rho = spectral_radius(PoincarePlant(study.model, orbit, study.layout.with_options(rate_gain_schedule=gentle))(xi).A)
    assert report["initial"]["spectral_radius"] == pytest.approx(rho, rel=1e-9)
    assert spectral_radius(PoincarePlant(study.model, orbit, study.layout)(xi).A) != pytest.approx(rho, rel=1e-3)
    assert report["settings"]["rate_gain_schedule"] == gentle
    assert_bad_study(tmp_path, {"h2": {"rate_gain_schedule": {"start": 0.0, "fraction": 0.3}}}, "rate_gain_schedule",
                     base="biped2d-exp")
