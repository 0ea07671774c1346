"""bipedctl.codegen: the compiled and buffered forms of a CasADi Function give its values."""

import casadi as cs
import numpy as np

from bipedctl.codegen import Buffered, compiled


def _function() -> cs.Function:
    x, y = cs.SX.sym("x", 3), cs.SX.sym("y", 2)
    return cs.Function("demo", [x, y], [cs.sin(x) * y[0], cs.dot(x, x) + y[1]])


def test_buffered_matches_a_plain_call_and_returns_fresh_arrays():
    f = Buffered(_function())
    rng = np.random.default_rng(0)
    first = None
    for _ in range(3):
        x, y = rng.normal(size=3), rng.normal(size=2)
        a, b = f(x, y)
        ref = _function()(x, y)
        assert np.allclose(a, np.array(ref[0]).ravel(), rtol=1e-15)
        assert np.allclose(b, np.array(ref[1]).ravel(), rtol=1e-15)
        if first is None:
            first = a.copy(), a
    assert np.array_equal(first[0], first[1])  # a later call did not overwrite an earlier result


def test_compiled_function_is_cached_on_disk(tmp_path, monkeypatch):
    monkeypatch.setenv("BIPEDCTL_CACHE", str(tmp_path))
    f = compiled(_function())
    libs = list((tmp_path / "codegen").glob("demo_*.so"))
    assert len(libs) == 1
    compiled(_function())  # a second build loads the same library
    assert list((tmp_path / "codegen").glob("demo_*.so")) == libs
    x, y = np.array([0.1, -0.2, 0.3]), np.array([2.0, 1.0])
    assert np.allclose(np.array(f(x, y)[0]).ravel(), 2.0 * np.sin(x))
