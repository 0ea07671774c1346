"""The post-impact correction (bipedctl/control/correction.py) on the planar orbit: the orbit
stays invariant, the production map's Jacobians and sensitivities are exact for the discrete
map, the simulator's nonlinear law linearizes to the same map, and the law starts every
phase with no feedback torque."""

import casadi as cs
import numpy as np
import pytest
from specs import law_option_fixtures

from bipedctl.config.controller import ControllerSpec
from bipedctl.config.errors import ConfigError
from bipedctl.config.loader import config_path
from bipedctl.control.correction import blend
from bipedctl.control.layout import ControllerLayout, load_controller
from bipedctl.sim.law import PhaseLaw

FRACTION = 0.3


layout, plant = law_option_fixtures(impact_correction=FRACTION)


def test_blend_is_c2_and_goes_from_one_to_zero():
    s = np.linspace(-0.5, 1.5, 2001)
    b, db = blend(s)
    assert b[0] == 1 and b[-1] == 0 and np.all(np.diff(b) <= 1e-15)
    np.testing.assert_allclose(np.gradient(b, s), db, atol=2e-3)
    for end in (0.0, 1.0):  # b' = b'' = 0 at both ends
        h = 1e-4
        assert abs(blend(end + h)[1]) < 1e-6 and abs(blend(end - h)[1]) < 1e-6


def test_orbit_invariant_and_jacobians_exact(plant, orbit, rng, check_law_option):
    assert all(len(ph.Ec) > 0 for ph in plant.phases.values())
    check_law_option(plant, orbit, rng, ControllerLayout.build(plant.model, plant.layout.spec.model_copy(
        update={"impact_correction": None})))


def test_simulator_law_linearizes_to_the_production_map(plant, orbit, study, check_simulator_linearization):
    """The rigid simulator's nonlinear corrected law has the production map's eigenvalues."""
    check_simulator_linearization(plant, orbit, study.model)


def test_a_phase_starts_without_feedback_torque(study, orbit, layout, rng):
    """u(x₀, x₀) is the feedforward u*(θ₀) whatever the error x₀ starts with; with the
    orbit's own start as x₀ the law is the paper's."""
    plain = ControllerLayout.build(study.model, layout.spec.model_copy(update={"impact_correction": None}))
    xi = layout.xi0 + 0.3 * rng.normal(size=layout.xi0.shape)
    for s in ("R", "L"):
        law, ref = PhaseLaw(study.model, orbit, layout, s, xi), PhaseLaw(study.model, orbit, plain, s, xi)
        zero = PhaseLaw(study.model, orbit, layout, s, 0 * xi)  # no feedback at all: u*(θ)
        x0 = law.start + 0.05 * rng.normal(size=law.start.size)
        np.testing.assert_allclose(np.array(law.fn(x0, x0)), np.array(zero.fn(x0, x0)), atol=1e-9)
        x = orbit.phase(s).nodes[:, 7] + 0.02 * rng.normal(size=law.start.size)
        np.testing.assert_allclose(np.array(law.fn(x, law.start)), np.array(ref.fn(x, ref.start)), atol=1e-6)
        # the correction has run out after its fraction of the phase: the paper's law again
        late = orbit.phase(s).nodes[:, -3] + 0.02 * rng.normal(size=law.start.size)
        np.testing.assert_allclose(np.array(law.fn(late, x0)), np.array(ref.fn(late, x0)), atol=1e-9)


def test_the_start_state_enters_only_where_the_state_does(study, orbit, layout):
    """Decentralization: u_i reads x₀ only through the signals it reads in x."""
    law = PhaseLaw(study.model, orbit, layout, "R", layout.xi0)
    on_x = np.array(cs.DM(law.fn.sparsity_jac("x", "u"), 1)) != 0
    on_x0 = np.array(cs.DM(law.fn.sparsity_jac("x0", "u"), 1)) != 0
    assert on_x0.any() and not np.any(on_x0 & ~on_x)


def test_correction_needs_the_output_family_and_a_fraction_below_one(tmp_path):
    sf = load_controller(config_path("controllers", "biped2d-state-feedback"))
    with pytest.raises(ValueError, match="output_pd"):
        ControllerSpec.model_validate(sf.model_dump() | {"impact_correction": 0.3})
    bad = tmp_path / "c.yaml"
    bad.write_text("family: output_pd\nimpact_correction: 0.95\nsubsystems: {human: {}, prosthesis: {}}\n")
    with pytest.raises(ConfigError, match="impact_correction"):
        load_controller(bad)


def test_a_soft_stance_switch_starts_the_phase_at_the_rigid_impact_of_the_touchdown(study, orbit, layout):
    """The soft simulators switch mid-touchdown, with half the weight on the new foot; the
    phase's x₀ is the rigid impact of x⁻, the state where the swing foot came down through
    the ground (sim.switching.TouchdownWatch, sim.law.switch_starts). The impact of an
    orbit's pre-impact state is the orbit's post-impact start, so from x* the first x₀ is
    exactly the orbit's; the next x⁻ of the compliant stride is near the orbit's end."""
    from bipedctl.sim.compliant import CompliantSimulator
    from bipedctl.sim.law import switch_starts

    starts = switch_starts(study.model)
    np.testing.assert_allclose(np.array(starts["R"](orbit.x_star)).ravel(), orbit.phase("L").nodes[:, 0], atol=1e-9)
    np.testing.assert_allclose(np.array(starts["L"](orbit.phase("L").nodes[:, -1])).ravel(),
                               orbit.phase("R").nodes[:, 0], atol=1e-9)
    sim = CompliantSimulator(study.model, orbit, layout, layout.xi0)
    seen = []
    sim.switch_starts = {s: (lambda x, f=f: seen.append(np.array(x)) or [f(x)]) for s, f in starts.items()}
    assert sim.next_touchdown(orbit.x_star) is not None
    assert len(seen) == 2
    np.testing.assert_allclose(seen[0], orbit.x_star, atol=1e-12)  # the walk starts at a touchdown
    assert np.linalg.norm(seen[1] - orbit.phase("L").nodes[:, -1]) < 0.3  # measured 0.25
