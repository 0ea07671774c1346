"""The symmetric gait's timing correction when the first-order optimum predictor is not
available (a singular KKT matrix, seen with objective: effort on the 3D robot): it falls
back to warm re-solves and still meets the speed and step length on the production grid."""

import pytest

import bipedctl.gait.optimize as opt
import bipedctl.gait.refine as refine
from bipedctl.config.loader import config_path
from bipedctl.gait import load_gait


class _Singular:
    def __init__(self, *args, **kwargs):
        raise RuntimeError("Factor is exactly singular")


def test_timing_correction_falls_back_to_warm_resolves(model2d, monkeypatch):
    # a tolerance the first refinement does not meet, so that a correction is needed
    spec = load_gait(config_path("gaits", "biped2d-0.6")).model_copy(update={"timing_tol": 1e-7})
    monkeypatch.setattr(refine, "OptimumPredictor", _Singular)
    messages = []
    sol = opt.solve_gait(model2d, spec, log=messages.append)
    assert any("predictor unavailable" in m for m in messages)
    assert any("corrected targets" in s["objective"] for s in sol.stages)
    m = opt.to_orbit(model2d, sol).metrics
    assert m["speed"] == pytest.approx(spec.speed, rel=1e-6)
    assert m["step_length"] == pytest.approx(spec.length, rel=1e-6)
