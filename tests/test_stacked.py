"""The blocked, stacked Crank–Nicolson path (pipeline.model.stepping) is the same scheme as
the general step of CoupledSystem, taken one step at a time."""

import numpy as np
import pytest
from helpers import exact_for, fluid, quiet_start, sine, start_from_exact, vessel

from pipeline.model import ModelOptions, Numerics, Problem, Simulation
from pipeline.model.stepping import end_recurrence

FIELDS = ("vz_mid_m_s", "vr_mid_m_s", "eta_zt_m", "eta_field_m", "pressure_field_pa", "vz_field_m_s", "vr_field_m_s")


def _pair(problem, num, corrections, bc="pressure", block=None, start_exact=False):
    out = []
    for per_step in (False, True):
        sim = Simulation(problem, num, ModelOptions(tuple(corrections), delta_boundary=bc))
        sim.per_step = per_step
        if block:
            sim.block_steps = block
        if start_exact:
            start_from_exact(sim, exact_for(problem))
        out.append((sim.run(), sim))
    return out


def _worst(a, b) -> float:
    worst = 0.0
    pairs = [(a.probes[c], b.probes[c]) for c in a.probes] + [(getattr(a, f), getattr(b, f)) for f in FIELDS]
    for x, y in pairs:
        scale = np.abs(y).max()
        if scale > 0:
            worst = max(worst, float(np.abs(x - y).max() / scale))
    return worst


CASES = [
    ((), "pressure"),
    (("delta",), "pressure"),
    (("delta",), "displacement"),
    (("epsilon",), "pressure"),
    (("delta", "epsilon"), "pressure"),
    (("delta", "epsilon"), "displacement"),
    (("delta", "epsilon-paper"), "pressure"),
]


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
@pytest.mark.parametrize("corrections,bc", CASES)
def test_blocked_path_equals_the_step_by_step_scheme(wall, corrections, bc):
    pr = Problem(vessel(wall_viscosity_pa_s=wall), fluid(), quiet_start(3000.0, 3.0), sine(1000.0, 2.0))
    # 71 steps: blocks of 16 leave a short last block (the fused schedule's special case; the
    # corrections, a block behind, step its rest alone); fields at 20, 40 and 60 steps, inside
    # the second to fourth blocks (151 steps had five more full blocks before the same short one)
    num = Numerics(0.071, 16, 9, 1e-3, 2e-3, 0.02, 0.02)
    (a, sa), (b, sb) = _pair(pr, num, corrections, bc, block=16)
    assert np.abs(b.probes["eta_mid_m"]).max() > 0
    assert _worst(a, b) < 1e-11
    # after the run the blocked simulation is consistent at its last level
    oa, ob = sa.observe(), sb.observe()
    for key in ("eta_m", "pressure_pa", "flow_m3_s", "vz_m_s"):
        assert np.allclose(oa[key], ob[key], rtol=1e-11, atol=1e-11 * np.abs(ob[key]).max()), key


def _block_case(per_step: bool, block: int | None = None):
    pr = Problem(vessel(wall_viscosity_pa_s=500.0), fluid(), sine(4000.0), sine(2000.0))
    sim = Simulation(pr, Numerics(0.2, 8, 9, 2e-3, 4e-3, 0.2, 0.0), ModelOptions(("delta", "epsilon")))
    sim.per_step = per_step
    if block:
        sim.block_steps = block
    start_from_exact(sim, exact_for(pr))
    return sim.run()


@pytest.fixture(scope="module")
def step_by_step():
    """The step-by-step run the block lengths are compared with (it has no block length)."""
    return _block_case(per_step=True)


@pytest.mark.parametrize("block", [1, 7, 64, 1000])
def test_block_length_does_not_change_the_solution(block, step_by_step):
    assert _worst(_block_case(per_step=False, block=block), step_by_step) < 1e-11


def test_end_recurrence_is_the_crank_nicolson_end_update():
    rng = np.random.default_rng(1)  # synthetic data
    C, gamma = 3.0, 7.0
    p_mid = rng.normal(size=(20, 2))
    eta = np.array([0.3, -0.2])
    expected = []
    for p in p_mid:
        eta = eta + (p - C * eta) / gamma
        expected.append(eta)
    got = end_recurrence(np.array([0.3, -0.2]), p_mid, C, gamma)
    assert np.allclose(got, expected, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("per_step", [False, True])
def test_advance_yields_the_kept_levels_in_order(per_step):
    pr = Problem(vessel(wall_viscosity_pa_s=500.0), fluid(), sine(4000.0), sine(2000.0))
    sim = Simulation(pr, Numerics(0.3, 8, 9, 2e-3, 2e-3, 0.3, 0.3))
    sim.per_step, sim.block_steps = per_step, 16
    levels = list(sim.advance(150, keep=lambda k: k % 7 == 0))
    assert [lv.k for lv in levels] == list(range(7, 151, 7))
    assert sim.n == 150
    # the last kept level (147) stepped on by three steps agrees with a fresh run to 147
    other = Simulation(pr, Numerics(0.3, 8, 9, 2e-3, 2e-3, 0.3, 0.3))
    list(other.advance(147))
    now = other.observe()
    then = other.observe(levels[-1])
    for key in ("eta_m", "pressure_pa", "flow_m3_s", "vz_m_s"):
        assert np.allclose(now[key], then[key], rtol=1e-12, atol=1e-12 * np.abs(now[key]).max()), key


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
@pytest.mark.parametrize("corrections", [(), ("delta",), ("delta", "epsilon"), ("epsilon-paper",)])
def test_blocked_path_equals_the_step_by_step_scheme_with_flux_ends(wall, corrections):
    """A flow inlet and a Windkessel outlet (the end node joins the pressure system, the
    capacitor pressure steps with it): the same scheme in both schedules."""
    import dataclasses

    from test_ends import _flow_windkessel

    pr = _flow_windkessel(quiet=True)
    pr = Problem(dataclasses.replace(pr.vessel, wall_viscosity_pa_s=wall), pr.fluid, pr.inlet, pr.outlet)
    num = Numerics(0.071, 16, 9, 1e-3, 2e-3, 0.02, 0.02)  # as above: a short last block of 16
    (a, _), (b, _) = _pair(pr, num, corrections, block=16)
    assert np.abs(b.probes["windkessel_pressure_pa"]).max() > 0
    assert _worst(a, b) < 1e-11


def test_end_recurrence_in_python_floats_is_the_array_recurrence_bit_for_bit():
    """stepping.end_recurrence steps η^{i+1} = a η^i + p^{i+1/2}/γ in Python floats: the
    same IEEE operations as the recurrence on arrays, so the same numbers exactly."""
    rng = np.random.default_rng(7)
    stiffness, gamma = 3.3e5, 0.5 * 3.3e5 + 1e3 / 5e-3
    for shape in ((200, 2), (64, 2, 3), (1, 2, 1), (0, 2)):
        p_mid, eta0 = rng.normal(size=shape) * 1e3, rng.normal(size=shape[1:]) * 1e-4
        a, eta, ref = 1.0 - stiffness / gamma, eta0.copy(), np.empty(shape)
        for i in range(shape[0]):
            eta = a * eta + p_mid[i] / gamma
            ref[i] = eta
        out = end_recurrence(eta0, p_mid, stiffness, gamma)
        assert out.shape == ref.shape and np.array_equal(out, ref)
