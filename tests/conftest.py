import bipedctl  # noqa: F401, I001  (first: it sets the BLAS thread count before numpy loads)
import numpy as np
import pytest

from bipedctl.cli.study import Study
from bipedctl.config.loader import config_path
from bipedctl.model import build_model, load_robot


@pytest.fixture(scope="session")
def model3d():
    return build_model(load_robot(config_path("robots", "biped3d")))


@pytest.fixture(scope="session")
def model2d():
    return build_model(load_robot(config_path("robots", "biped2d")))


@pytest.fixture(params=["biped2d", "biped3d"], scope="session")
def model(request, model2d, model3d):
    return {"biped2d": model2d, "biped3d": model3d}[request.param]


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


# -- the planar study, its orbit designed once per test session in a private cache --
@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    import os

    d = tmp_path_factory.mktemp("cache")
    old = os.environ.get("BIPEDCTL_CACHE")
    os.environ["BIPEDCTL_CACHE"] = str(d)
    yield d
    if old is None:
        del os.environ["BIPEDCTL_CACHE"]
    else:
        os.environ["BIPEDCTL_CACHE"] = old


@pytest.fixture(scope="session")
def study(cache):
    return Study.open(config_path("studies", "biped2d-exp"))


@pytest.fixture(scope="session")
def orbit(study):
    return study.orbit()




@pytest.fixture(scope="session")
def planar_plant(study, orbit):
    from bipedctl.poincare import PoincarePlant

    return PoincarePlant(study.model, orbit, study.layout)


@pytest.fixture(scope="session")
def planar_design(planar_plant, study):
    """design(target_rho, max_iter): a converged planar exp design (w = 0.1), memoized."""
    from bipedctl.bmi import design_exp

    done = {}

    def design(target_rho: float, max_iter: int):
        key = (target_rho, max_iter)
        if key not in done:
            res = design_exp(planar_plant, study.layout.xi0, w=0.1, max_iter=max_iter, target_rho=target_rho)
            assert res.status == "converged"
            done[key] = res
        return done[key]

    return design


def _strict_json(path) -> bool:
    import json

    def refuse(name):
        raise ValueError(name)

    try:
        json.loads(path.read_text(), parse_constant=refuse)
    except ValueError:
        return False
    return True


@pytest.fixture(scope="session", autouse=True)
def reports_are_strict_json(tmp_path_factory):
    """After the session: every JSON file the suite's runs wrote parses without NaN/Infinity."""
    yield
    bad = [p for p in tmp_path_factory.getbasetemp().rglob("*.json") if not _strict_json(p)]
    assert not bad, f"reports with NaN or Infinity: {bad[:5]}"


@pytest.fixture
def check_jacobians():
    """check(plant, orbit, xi, rng): A against central differences of the nonlinear stride
    (chart of S) and ∂A/∂ξ_k, ∂B/∂ξ_k of 4 random free entries against central differences in
    ξ (the map is affine per stage in ξ, so steps of 1e-3 are fine); returns DP."""

    def check(plant, orbit, xi, rng, params: int = 4):
        DP, B, dDP, dB = plant.full_jacobians(xi)
        xs, eps, U = orbit.x_star, 1e-6, plant.chart
        A_fd = np.column_stack([(plant.stride(xs + eps * e, xi) - plant.stride(xs - eps * e, xi)) / (2 * eps)
                                for e in np.eye(len(xs))])
        assert np.abs(U.T @ (A_fd - DP) @ U).max() < 1e-5 * np.abs(U.T @ DP @ U).max()
        for k in rng.choice(len(plant.free), params, replace=False):
            e = np.zeros_like(xi)
            e[plant.free[k]] = 1e-3
            Dp, Bp, _, _ = plant.full_jacobians(xi + e)
            Dm, Bm, _, _ = plant.full_jacobians(xi - e)
            assert np.abs((Dp - Dm) / 2e-3 - dDP[k]).max() < 1e-5 * np.abs(dDP[k]).max()
            assert np.abs((Bp - Bm) / 2e-3 - dB[k]).max() < 1e-5 * max(np.abs(dB[k]).max(), 1e-12)
        return DP

    return check


@pytest.fixture
def check_law_option(check_jacobians):
    """check(plant, orbit, rng, plain): with a law option on (the plant's layout), the orbit
    stays invariant at a random ξ, the map's Jacobians and ξ-sensitivities are exact
    (check_jacobians), and the Jacobian differs from the ``plain`` layout's (the option is in
    the map, not ignored)."""
    from bipedctl.poincare import PoincarePlant

    def check(plant, orbit, rng, plain):
        lay = plant.layout
        xi = lay.xi0 + 0.3 * rng.normal(size=lay.xi0.shape)
        xs = orbit.x_star
        assert np.abs(plant.stride(xs, xi) - xs).max() < 1e-7
        DP = check_jacobians(plant, orbit, xi, rng)
        other = PoincarePlant(plant.model, orbit, plain).full_jacobians(xi)[0]
        U = plant.chart
        assert np.abs(U.T @ (other - DP) @ U).max() > 1e-2 * np.abs(U.T @ DP @ U).max()

    return check


@pytest.fixture
def check_simulator_linearization():
    """check(plant, orbit, model): the rigid simulator's nonlinear law, differenced over one
    stride from x*, has the production map's three leading |λ|. The map's RK4 grid differs
    from the adaptive simulator by ~1e-4 of A (README; another machine's rounding of the gait
    moved the leading |λ| 2.2e-4); a missing term of the law changes them by percents."""
    from bipedctl.sim.rigid import RigidSimulator

    def check(plant, orbit, model):
        lay = plant.layout
        sim = RigidSimulator(model, orbit, lay, lay.xi0, rtol=1e-11)
        xs, eps, U = orbit.x_star, 1e-5, plant.chart

        def ret(x):
            return sim.run(x, steps=2).samples[-1]

        A_sim = U.T @ np.column_stack([(ret(xs + eps * u) - ret(xs - eps * u)) / (2 * eps) for u in U.T])
        lam_sim = np.sort(np.abs(np.linalg.eigvals(A_sim)))[::-1]
        lam_map = np.sort(np.abs(np.linalg.eigvals(plant(lay.xi0).A)))[::-1]
        np.testing.assert_allclose(lam_sim[:3], lam_map[:3], rtol=5e-4, atol=5e-4 * lam_map[0])

    return check
