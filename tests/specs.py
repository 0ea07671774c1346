"""Shipped specs as dictionaries to edit and write elsewhere in a test."""

import yaml

from bipedctl.config.loader import config_path


def study_spec(name: str) -> dict:
    """The shipped study ``name`` with its file references made absolute."""
    src = config_path("studies", name)
    spec = yaml.safe_load(src.read_text())
    for key in ("robot", "gait", "controller", "orbit"):
        if key in spec:
            spec[key] = str((src.parent / spec[key]).resolve())
    if "first_stage" in spec.get("h2", {}):
        spec["h2"]["first_stage"] = str((src.parent / spec["h2"]["first_stage"]).resolve())
    return spec


def assert_bad_study(tmp_path, changes: dict, where: str, base: str = "biped3d-exp") -> None:
    """``design exp`` on the shipped study ``base`` with ``changes``: a config error naming
    ``where``, exit 2, no traceback and no output folder."""
    from typer.testing import CliRunner

    from bipedctl.cli.main import app

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_spec(base) | changes))
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["design", "exp", str(path), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert where in res.output and "Traceback" not in res.output
    assert not out.exists()



def law_option_fixtures(**options):
    """Module fixtures (layout, plant): the study's law with controller ``options`` changed
    (e.g. a rate-gain schedule or a post-impact correction) and its PoincarePlant on the
    session's orbit. Assign them to module names: ``layout, plant = law_option_fixtures(...)``."""
    import pytest

    from bipedctl.control.layout import ControllerLayout
    from bipedctl.poincare import PoincarePlant

    @pytest.fixture(scope="module")
    def layout(study):
        return ControllerLayout.build(study.model, study.layout.spec.model_copy(update=options))

    @pytest.fixture(scope="module")
    def plant(study, orbit, layout):
        return PoincarePlant(study.model, orbit, layout)

    return layout, plant
