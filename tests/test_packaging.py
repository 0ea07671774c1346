"""A wheel (a non-editable install) carries the shipped specs and orbit that the default
study loads: they are package data under bipedctl/configs."""

import subprocess
import sys
import zipfile
from pathlib import Path

from bipedctl.config.loader import CONFIG_ROOT, config_path

REPO = Path(__file__).resolve().parents[1]


def test_shipped_specs_resolve_inside_the_package():
    assert CONFIG_ROOT.parent.name == "bipedctl"
    for kind, name in (("studies", "biped3d-exp"), ("robots", "biped3d"), ("gaits", "biped3d-0.6")):
        assert config_path(kind, name).is_file()


def test_wheel_contains_the_default_study_and_its_orbit(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps",
                    "-q", "-w", str(tmp_path)], check=True, capture_output=True)
    (wheel,) = tmp_path.glob("bipedctl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {f"bipedctl/configs/{p.relative_to(REPO / 'configs')}" for p in (REPO / "configs").rglob("*")
               if p.is_file()}
    assert {"bipedctl/configs/studies/biped3d-exp.yaml", "bipedctl/configs/orbits/biped3d-0.6.npz"} <= shipped
    assert shipped <= names


def test_every_shipped_study_is_a_valid_spec():
    """Each shipped study parses, and the robot, gait and controller it names exist: a typo in
    a study only a long design would read fails here in milliseconds."""
    from bipedctl.config.study import load_study

    studies = sorted((REPO / "configs" / "studies").glob("*.yaml"))
    assert len(studies) > 10
    from bipedctl.cli.design import first_stages

    for path in studies:
        spec, folder = load_study(path)
        for ref in (spec.robot, spec.gait, spec.controller):
            assert (folder / ref).is_file(), (path.name, ref)
        first_stages(path)  # the H2 stages it runs first exist and form no cycle
    assert [p.name for p in first_stages(config_path("studies", "biped3d-exp"))] == ["biped3d-h2-touchdown.yaml"]
