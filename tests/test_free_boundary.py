"""The free-boundary formulation (4.17) against exact answers, its own balances and orders,
and the expansion of section 5 against it. The vessel is Table 4.1's latex tube; the
forcings are synthetic."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import fit_order, fluid, numerics, quiet_start, vessel

from pipeline.model import (
    FlowEnd,
    FourierPressure,
    FreeBoundary,
    ModelOptions,
    ParameterError,
    Problem,
    ResistanceEnd,
    Simulation,
    SimulationError,
    WindkesselEnd,
)
from pipeline.model.exact import steady_nonlinear

FB = ModelOptions((), formulation="free-boundary")


def spectral(duration_s, nz, nr, dt, out=None) -> object:
    return replace(numerics(duration_s, nz, nr, dt, out=out), radial_basis="spectral")


def test_steady_solution_of_the_nonlinear_problem_is_reached_at_second_order_in_z():
    # exact: every section a Poiseuille flow of radius a = C R^2/(C R - p) (exact.steady_nonlinear);
    # a viscous fluid (0.5 Pa s, synthetic) makes the steady state quick to reach; delta = 0.07.
    # After 3 s from rest the transient left is 6e-5 of the 32 cells' error (3.04595e-8 against
    # 3.04576e-8 after 4 s; fitted orders -1.99373 / -1.99378); after 2 s it is not (6.4e-8).
    # The step stays 4 ms: with 10 ms the 32 cells' stiff modes are not damped by 4 s (3.4e-4)
    v, f = vessel(), fluid(viscosity_pa_s=0.5)
    amp = 16000.0
    pr = Problem(v, f, FourierPressure(1.0, amp), FourierPressure(1.0, amp / 2))
    errs, flows = [], []
    for nz in (8, 16, 32):
        sim = FreeBoundary(pr, spectral(3.0, nz, 7, 4e-3, out=0.5), FB)
        res = sim.run()
        ex = steady_nonlinear(v, f, amp, amp / 2, sim.axial.z)
        errs.append(np.abs(res.eta_field_m[-1] - ex["eta_m"]).max() / ex["eta_m"].max())
        flows.append(abs(res.probes["flow_mid_m3_s"][-1] - ex["flow_m3_s"]) / ex["flow_m3_s"])
    assert errs[-1] < 1e-7 and flows[-1] < 2e-6
    assert fit_order([8, 16, 32], errs) == pytest.approx(-2.0, abs=0.1)
    assert fit_order([8, 16, 32], flows) == pytest.approx(-2.0, abs=0.1)


def _balances(pr: Problem, steps: int = 120) -> tuple[float, float]:
    return _balances_on(FreeBoundary(pr, spectral(0.24, 16, 10, 2e-3), FB), steps)


def _balances_on(sim, steps: int) -> tuple[float, float]:
    worst_e = worst_v = scale_e = 0.0
    for _ in range(steps):
        e0, v0 = sim.energy(), sim.volume()
        for _ in sim.advance(1):
            pass
        bal, q = sim.step_balance(), sim.step_end_flows()
        scale_e = max(scale_e, abs(bal["work"]) * sim.dt)
        worst_e = max(worst_e, abs(sim.energy() - e0 - sim.dt * (bal["work"] - bal["viscous"] - bal["wall"])))
        worst_v = max(worst_v, abs(sim.volume() - v0 - sim.dt * (q[0] - q[1])) / sim.volume())
    return worst_e / scale_e, worst_v


def test_two_cells_between_pressure_ends_leave_one_unknown_and_still_balance():
    pr = Problem(vessel(wall_viscosity_pa_s=3000.0), fluid(), quiet_start(8000.0), quiet_start(4000.0))
    err_e, err_v = _balances_on(FreeBoundary(pr, spectral(0.1, 2, 8, 2e-3), FB), 50)
    assert err_e < 1e-11 and err_v < 1e-13
    # and the expansion on the same grid
    assert np.isfinite(Simulation(pr, spectral(0.1, 2, 8, 2e-3), ModelOptions()).run().probes["flow_mid_m3_s"]).all()


@pytest.mark.parametrize("wall_viscosity", [0.0, 3000.0])
def test_discrete_energy_and_volume_balance_close_on_the_moving_domain(wall_viscosity):
    """Kinetic energy on the moving domain + wall energy change by the work at the ends minus
    the viscous and wall dissipation; the volume by the end flows: to round-off and the
    iteration's tolerance (module docstring of pipeline.model.free_boundary)."""
    pr = Problem(vessel(wall_viscosity_pa_s=wall_viscosity), fluid(), quiet_start(8000.0), quiet_start(4000.0))
    err_e, err_v = _balances(pr)
    assert err_e < 1e-11 and err_v < 1e-13


@pytest.mark.parametrize("outlet", [ResistanceEnd(3e7, 0.0, "outlet"), WindkesselEnd(2e7, 1e-9, 1.5e8, side="outlet")])
def test_balances_close_with_a_flow_inlet_and_a_flux_outlet(outlet):
    qin = FourierPressure(1.0, 2e-4, (-2e-4,), ())
    pr = Problem(vessel(wall_viscosity_pa_s=3000.0), fluid(), FlowEnd(qin, "inlet"), outlet)
    err_e, err_v = _balances(pr)
    assert err_e < 1e-11 and err_v < 1e-13


def _run(pr, nz, nr, dt, duration=0.4, out=0.04, corrections=()):
    return FreeBoundary(pr, spectral(duration, nz, nr, dt, out=out), replace(FB, corrections=corrections)).run()


def _differences(results, column):
    return [np.abs(a.probes[column] - b.probes[column]).max() for a, b in zip(results, results[1:], strict=False)]


def test_observed_order_two_in_time_and_space_and_spectral_in_r():
    pr = Problem(vessel(), fluid(), quiet_start(4000.0), quiet_start(2000.0))
    in_t = [_run(pr, 16, 10, dt) for dt in (4e-3, 2e-3, 1e-3)]
    in_z = [_run(pr, 8, 10, 2e-3), in_t[1], _run(pr, 32, 10, 2e-3)]  # in_t[1]: 16 cells, 2e-3 s
    for column in ("eta_mid_m", "flow_mid_m3_s", "pressure_mid_pa"):
        d = _differences(in_t, column)
        assert np.log2(d[0] / d[1]) == pytest.approx(2.0, abs=0.15), column
        d = _differences(in_z, column)
        assert np.log2(d[0] / d[1]) == pytest.approx(2.0, abs=0.15), column
    ref = _run(pr, 16, 16, 2e-3)
    errs = [
        np.abs(_run(pr, 16, nr, 2e-3).probes["flow_mid_m3_s"] - ref.probes["flow_mid_m3_s"]).max() for nr in (5, 7, 9)
    ]
    assert errs[0] > 10 * errs[1] > 100 * errs[2]  # faster than any power of the node count


def test_expansion_of_section_5_is_consistent_with_the_free_boundary_solution():
    """Two independent discretisations meet asymptotically: the zeroth order differs from the
    free-boundary solution by O(delta), the delta-corrected expansion by O(delta^2)."""
    v, f = vessel(), fluid()
    amps = [250.0, 500.0, 1000.0]  # delta = 0.007 .. 0.027
    e0, e1, deltas = [], [], []
    for a in amps:
        pr = Problem(v, f, quiet_start(a), quiet_start(a / 2))
        num = spectral(0.5, 32, 12, 2.5e-3, out=2.5e-3)
        fb = FreeBoundary(pr, num, FB).run()
        ex = Simulation(pr, num, ModelOptions(("delta",))).run()
        ref = fb.probes["eta_mid_m"]
        deltas.append(np.abs(ref).max() / v.radius_m)
        e0.append(np.abs(ex.probes["eta00_mid_m"] - ref).max())
        e1.append(np.abs(ex.probes["eta_mid_m"] - ref).max())
    rel0 = np.array(e0) / (np.array(deltas) * v.radius_m)
    assert fit_order(deltas, rel0) == pytest.approx(1.0, abs=0.08)
    assert fit_order(deltas, np.array(e1) / (np.array(deltas) * v.radius_m)) == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize("name", ["epsilon-paper", "epsilon"])
def test_epsilon_correction_on_the_moving_domain_meets_the_expansions_at_small_amplitude(name):
    """(4.26) on the moving domain against (5.5)-(5.6) on the fixed one, and the consistent
    correction on the zeroth order's moving domain against the expansion's about the radius R:
    each pair differs by O(delta) (relative), so halving the amplitude halves the difference."""
    v, f = vessel(), fluid()
    diffs = {"flow10_mid_m3_s": [], "eta10_mid_m": []}
    for a in (250.0, 500.0):
        pr = Problem(v, f, quiet_start(a), quiet_start(a / 2))
        num = spectral(0.4, 16, 10, 2e-3, out=2e-3)
        fb = FreeBoundary(pr, num, replace(FB, corrections=(name,))).run()
        ex = Simulation(pr, num, ModelOptions((name,))).run()
        for column, d in diffs.items():
            q = ex.probes[column]
            if name == "epsilon" or column.startswith("flow"):  # (5.6) has no displacement of its own
                d.append(np.abs(fb.probes[column] - q).max() / np.abs(q).max())
    # measured at delta = 0.011: (4.26) 0.03 in flow; consistent 1.2 delta in flow, 6 delta in eta
    for d in diffs.values():
        if d:
            assert d[1] == pytest.approx(2 * d[0], rel=0.15) and d[1] < 0.1


def test_kinematic_condition_holds_on_the_moving_wall():
    pr = Problem(vessel(), fluid(), quiet_start(4000.0), quiet_start(2000.0))
    sim = FreeBoundary(pr, spectral(0.2, 16, 10, 1e-3), replace(FB, corrections=("epsilon",)))
    for _ in sim.advance(150):
        pass
    obs = sim.observe()
    q = obs["flow00_m3_s"]
    a = sim.R + sim.state0.eta[1:-1]
    eta_t = (q[:-1] - q[1:]) / (2 * np.pi * a * sim.axial.volume[1:-1])
    assert np.allclose(obs["vr_m_s"][-1], eta_t, rtol=1e-12, atol=1e-15)
    # the profile reported on the physical radius: its last node on the wall R + eta
    row = sim.observe_probes()
    assert row.r_m[-1] == pytest.approx(sim.R + row.values["eta_mid_m"], rel=1e-14)


def test_periodic_start_from_the_expansion_reaches_the_periodic_tolerance():
    # stepping from the expansion's orbit: the transient left is the nonlinear difference
    v, f = vessel(wall_viscosity_pa_s=3000.0), fluid(viscosity_pa_s=0.02)
    pr = Problem(v, f, FourierPressure(1.0, 2000.0, (-2000.0,), ()), FourierPressure(1.0, 1000.0, (-1000.0,), ()))
    num = replace(spectral(20.0, 16, 8, 1e-2, out=1e-2), start="periodic", periodic_tolerance=1e-5)
    res = FreeBoundary(pr, num, FB).run()
    assert res.periodicity["met"] and res.periodicity["change"]["max"] < 1e-5
    assert res.periodicity["cycles"] < 10


@pytest.mark.parametrize("scale", [0.05, 5.0])
def test_the_cells_solve_meets_the_direct_solution_by_its_series_and_past_it(scale):
    """The cells' operator D⁻¹ − κ Ŝ (Ŝ skew in the eigenbasis of (K, M)) solved by the bounded
    Neumann series (q ≤ 0.05) and directly (q up to 5), against the residual of every system."""
    pr = Problem(vessel(), fluid(), quiet_start(4000.0), quiet_start(2000.0))
    sim = FreeBoundary(pr, spectral(0.1, 6, 11, 1e-3), FB)
    shat = sim.Shat
    assert np.abs(shat + shat.T).max() < 1e-12 * np.abs(shat).max()
    rng = np.random.default_rng(7)
    nf, nb, nc = sim.unit.n_free, 3, sim.axial.n_cells
    rhs = rng.standard_normal((nf, nb, nc))
    dinv = 1.0 / (sim.rho_dt + sim.lam_col * rng.uniform(0.5, 2.0, nc) * (sim.mu / sim.R**2))
    kap = rng.uniform(-1.0, 1.0, (nb, nc)) * scale * sim.rho / (sim.dt * sim.shat_norm)
    x = sim._cell_solve(rhs, kap, dinv, 1e-12)
    worst = 0.0
    for b in range(nb):
        for e in range(nc):
            a = np.diag(1.0 / dinv[:, e]) - kap[b, e] * shat
            worst = max(worst, np.abs(a @ x[:, b, e] - rhs[:, b, e]).max() / np.abs(rhs[:, b, e]).max())
    assert worst < 1e-11


def test_a_step_is_one_predictor_pass_and_one_corrector_pass():
    """The design the free-boundary formulation's cost rests on (module docstring): with the
    predictor, the corrector's Newton iteration meets its tolerance, by the bound on its
    quadratic remainder, in one pass; the latex tube at delta ~ 0.08 with 5 ms steps."""
    amp = 8532.6 / 4
    pr = Problem(vessel(), fluid(), quiet_start(amp), quiet_start(amp / 2))
    sim = FreeBoundary(pr, spectral(0.6, 16, 12, 5e-3), ModelOptions(("epsilon",), formulation="free-boundary"))
    sim.run()
    assert set(sim.iterations) == {2}


def test_the_geometry_check_keeps_a_large_fast_wall_motion_stable():
    """δ ≈ 0.65 on an elastic wall (latex tube, A = 14 kPa, synthetic): the predicted geometry
    alone lets a grid-scale oscillation grow until the wall collapses at t ≈ 0.73 s; repeating
    the corrector from the geometry it produced keeps the step on the implicit scheme."""
    pr = Problem(vessel(), fluid(), quiet_start(14000.0), quiet_start(7000.0))
    sim = FreeBoundary(pr, spectral(0.9, 16, 12, 5e-3), FB)
    res = sim.run()
    assert np.isfinite(res.probes["flow_mid_m3_s"]).all() and max(sim.corrections) > 1
    unchecked = FreeBoundary(pr, spectral(0.9, 16, 12, 5e-3), FB)
    unchecked.geometry_tolerance = math.inf
    with pytest.raises(SimulationError, match="collapsed"):
        unchecked.run()


def test_bad_options_and_failures_are_one_clear_error():
    pr = Problem(vessel(), fluid(), quiet_start(4000.0), quiet_start(2000.0))
    with pytest.raises(ParameterError, match='no "delta"'):
        ModelOptions(("delta",), formulation="free-boundary")
    with pytest.raises(ParameterError, match="formulation"):
        ModelOptions((), formulation="moving")
    with pytest.raises(ParameterError, match="spectral"):
        FreeBoundary(pr, numerics(0.1, 8, 9, 1e-3), FB)
    with pytest.raises(ParameterError, match="viscous"):
        FreeBoundary(
            Problem(vessel(), fluid(viscosity_pa_s=0.0), quiet_start(1.0), quiet_start(1.0)),
            spectral(0.1, 8, 9, 1e-3),
            FB,
        )
    with pytest.raises(ParameterError, match="second-order"):
        FreeBoundary(pr, spectral(0.1, 8, 9, 1e-3), replace(FB, scheme="douglas-rachford"))
    with pytest.raises(ParameterError, match="periodic_tolerance"):
        FreeBoundary(pr, replace(spectral(1.0, 8, 9, 1e-3), start="periodic"), FB)
    # a suction that empties the tube under the linear law (the deformed one keeps R + eta > 0
    # at any pressure): the wall collapses, named with its time
    collapse = Problem(vessel(), fluid(), quiet_start(-1.0e5), quiet_start(-1.0e5))
    with pytest.raises(SimulationError, match=r"collapsed \(R \+ eta <= 0\) at z = .* t = "):
        FreeBoundary(collapse, spectral(0.5, 8, 7, 1e-3), replace(FB, pressure_law="linear")).run()
    # a pressure that reaches C0 R, where the deformed law's displacement diverges
    burst = Problem(vessel(), fluid(), quiet_start(1.0e5), quiet_start(1.0e5))
    with pytest.raises(SimulationError, match="no displacement|deformed law's displacement diverges"):
        FreeBoundary(burst, spectral(0.5, 8, 7, 1e-3), FB).run()
    # an iteration that cannot converge in its passes is an error, never a silent result (one
    # pass usually meets the tolerance, by the bound on its quadratic remainder: not 1e-30's)
    sim = FreeBoundary(pr, spectral(0.1, 8, 7, 1e-3), FB)
    sim.max_iterations, sim.tolerance = 1, 1e-30
    with pytest.raises(SimulationError, match=r"did not converge in 1 passes at t = "):
        sim.run()
    # and a geometry that does not settle in its corrector passes
    sim = FreeBoundary(pr, spectral(0.1, 8, 7, 1e-3), FB)
    sim.geometry_tolerance, sim.max_geometry_passes = 0.0, 1
    with pytest.raises(SimulationError, match=r"geometry did not settle in 1 corrector passes at t = "):
        sim.run()


# -- blood's viscosity (4e-3 Pa s), the default time step from rest, the wall's grid scale -------

BLOOD = 4.0e-3


def test_steady_state_with_blood_is_the_exact_one_by_the_periodic_start():
    """Constant end pressures 16 kPa and 30 Pa below (delta = 0.14, U = 0.34 m/s, Re 1900):
    the periodic start's shooting (from the expansion's steady state) reaches the exact
    steady solution of (4.17), where stepping from rest would need the viscous time
    R²/(ν j₀₁²) = 5.5 s many times over."""
    v, f = vessel(), fluid(viscosity_pa_s=BLOOD)
    amp, drop = 16000.0, 30.0
    pr = Problem(v, f, FourierPressure(1.0, amp), FourierPressure(1.0, amp - drop))
    num = replace(spectral(2.0, 16, 7, 1e-2, out=0.5), start="periodic", periodic_tolerance=1e-10)
    sim = FreeBoundary(pr, num, FB)
    assert sim.shooting is not None and sim.shooting.converged and sim.shooting.periods <= 10  # measured: 6
    res = sim.run()
    ex = steady_nonlinear(v, f, amp, amp - drop, sim.axial.z)
    assert np.abs(res.eta_field_m[-1] - ex["eta_m"]).max() / ex["eta_m"].max() < 1e-9  # measured: 8e-13
    assert abs(res.probes["flow_mid_m3_s"][-1] - ex["flow_m3_s"]) / ex["flow_m3_s"] < 1e-8  # measured: 5e-11


def test_default_step_from_rest_follows_the_wave_speed():
    """A run from rest (and a forcing without harmonics) gets a wave Courant number c Δt/Δz
    of at most 1 (resolution.COURANT_FROM_REST); a periodic start keeps the step its forced
    harmonics need (the latex tube's 5 ms, Courant 1.8)."""
    from pipeline.model.resolution import default_numerics

    v, f = vessel(), fluid(viscosity_pa_s=BLOOD)
    c = math.sqrt(v.radius_m * v.stiffness_pa_m / (2.0 * f.density_kg_m3))
    constant = Problem(v, f, FourierPressure(1.0, 16000.0), FourierPressure(1.0, 8000.0))
    wave = Problem(v, fluid(), FourierPressure(1.0, 4266.3, (-4266.3,)), FourierPressure(1.0, 4266.3, (-4099.8,)))

    def courant(num):
        return c * num.time_step_s * num.axial_cells / v.length_m

    assert courant(default_numerics(constant, 2.0)) <= 1.0  # was 10 ms: 3.6
    assert courant(default_numerics(constant, 2.0, start="rest")) <= 1.0
    assert courant(default_numerics(wave, 2.0, start="rest")) <= 1.0
    periodic = default_numerics(wave, 2.0)
    assert periodic.start == "periodic" and periodic.time_step_s == pytest.approx(5e-3)


def test_an_elastic_wall_started_from_rest_with_blood_takes_one_corrector_pass():
    """The latex tube (elastic wall) with blood, 16 kPa and 8 kPa switched on at t = 0, at the
    default resolution (spectral, from rest): one corrector pass per step and no grid-scale
    wall, as the expansion (measured with the former 10 ms step, Courant 3.6: 2.0 passes on
    average at 16 kPa, 2.9 and up to 6 at 30 kPa, and a failure to settle at 50 kPa)."""
    from pipeline.model.resolution import default_numerics

    pr = Problem(vessel(), fluid(viscosity_pa_s=BLOOD), FourierPressure(1.0, 16000.0), FourierPressure(1.0, 8000.0))
    num = default_numerics(pr, 1.0, start="rest", radial_basis="spectral")
    sim = FreeBoundary(pr, num, FB)
    res = sim.run()
    assert np.mean(sim.corrections) <= 1.05 and max(sim.corrections) <= 2  # measured: 1.008, 2
    assert not res.regime["grid_oscillation_flag"] and res.regime["grid_oscillation"] < 0.02  # measured: 0.008
    assert not any("grid-scale" in w for w in res.warnings)
    expansion = Simulation(pr, num, ModelOptions(())).run()
    assert not expansion.regime["grid_oscillation_flag"]


def test_a_wall_with_a_grid_scale_oscillation_is_warned_and_flagged():
    """30 kPa switched on from rest with blood (delta ~ 0.4, synthetic): the wave front
    steepens beyond what 16 cells resolve and the wall ends with a grid-scale part of 0.1 of
    max|eta| (measured); the run says so in a warning line and the regime's flag."""
    from pipeline.model.validity import GRID_OSCILLATION_LIMIT, grid_oscillation

    # the measure itself: 1 for the grid's +-1 mode, sin^2(k dz/2) for a wave, 0 at rest
    z = np.arange(33.0)
    assert grid_oscillation((-1.0) ** z) == pytest.approx(1.0)
    assert grid_oscillation(np.sin(0.3 * z)) == pytest.approx(math.sin(0.15) ** 2, rel=1e-3)
    assert grid_oscillation(np.zeros((3, 33))) == 0.0
    pr = Problem(vessel(), fluid(viscosity_pa_s=BLOOD), FourierPressure(1.0, 30000.0), FourierPressure(1.0, 15000.0))
    res = FreeBoundary(pr, spectral(1.0, 16, 9, 1e-3, out=1e-2), FB).run()
    assert res.regime["grid_oscillation"] > GRID_OSCILLATION_LIMIT and res.regime["grid_oscillation_flag"]
    assert any("grid-scale oscillation" in w for w in res.warnings)


@pytest.mark.parametrize(
    "inlet,outlet",
    [
        (FlowEnd(FourierPressure(1.0, 2e-4, (-2e-4,), ()), "inlet"), WindkesselEnd(2e7, 1e-9, 1.5e8, side="outlet")),
        (FlowEnd(FourierPressure(1.0, 2e-4, (-2e-4,), ()), "inlet"), ResistanceEnd(3e7, 0.0, "outlet")),
        (quiet_start(4000.0), FlowEnd(FourierPressure(1.0, 1e-4, (-1e-4,), ()), "outlet")),
    ],
)
def test_consistent_epsilon_on_the_free_boundary_keeps_the_flow_ends_and_the_mass(inlet, outlet):
    """The consistent ε-correction obeys every end's law without forcing and its own mass
    balance: the total meets a prescribed flow and conserves mass over the run to round-off;
    (4.26), a flow with no storage and no end law, does neither (the checks can fail)."""
    pr = Problem(vessel(wall_viscosity_pa_s=3000.0), fluid(), inlet, outlet)
    runs = {
        name: FreeBoundary(pr, spectral(0.3, 16, 10, 2e-3, out=2e-3), replace(FB, corrections=(name,))).run()
        for name in ("epsilon", "epsilon-paper")
    }
    good, paper = runs["epsilon"].verification, runs["epsilon-paper"].verification
    assert abs(good["mass_balance"]) < 1e-12 and good["flow_end_residual"] < 1e-12
    assert abs(paper["mass_balance"]) > 1e-5 and paper["flow_end_residual"] > 1e-5
    q10 = runs["epsilon"].probes["flow10_mid_m3_s"]
    assert np.abs(q10).max() > 1e-4 * np.abs(runs["epsilon"].probes["flow00_mid_m3_s"]).max()
    assert np.abs(runs["epsilon"].probes["eta10_mid_m"]).max() > 0


def test_consistent_epsilon_on_the_free_boundary_is_periodic_by_shooting_and_conserves_mass():
    """Started periodic (the shooting linearises the correction with the zeroth order), the
    corrected run's probes repeat to the tolerance and its mass balance holds to round-off."""
    qin = FourierPressure(1.0, 2e-4, (-2e-4,), ())
    pr = Problem(vessel(wall_viscosity_pa_s=3000.0), fluid(), FlowEnd(qin, "inlet"), ResistanceEnd(3e7, 0.0, "outlet"))
    num = replace(spectral(2.0, 8, 8, 1e-2, out=1e-2), start="periodic", periodic_tolerance=1e-8)
    sim = FreeBoundary(pr, num, replace(FB, corrections=("epsilon",)))
    assert sim.shooting is not None and sim.shooting.converged
    res = sim.run()
    assert res.periodicity["met"] and res.periodicity["change"]["max"] < 1e-8
    assert abs(res.verification["mass_balance"]) < 1e-12 and res.verification["flow_end_residual"] < 1e-12


def test_total_end_pressure_of_the_consistent_epsilon_on_the_free_boundary_is_the_dynamic_pressure():
    """epsilon_boundary = "total": at a pressure end the correction's pressure is the O(ε) part
    of (3.5), −ρ⟨v⁰²⟩/2 of the zeroth order's end profile; "static" leaves it at 0."""
    pr = Problem(vessel(), fluid(), quiet_start(4000.0), quiet_start(2000.0))
    num = spectral(0.2, 16, 10, 2e-3, out=2e-3)
    opts = replace(FB, corrections=("epsilon",), epsilon_boundary="total")
    sim = FreeBoundary(pr, num, opts)
    for _ in sim.advance(60):
        pass
    lv = sim.current()
    eta = lv.eta0[None]
    q0 = sim.flow(eta, lv.vel0[None])
    p0 = sim._level_pressures([lv])
    _, q_out0 = sim._ends_at([lv], q0, eta)
    _, p1, _, _ = sim._correction_levels([lv], eta, q0, p0, q_out0)
    u = lv.vel0
    for node, cell, beside in ((0, 0, 1), (-1, -1, -2)):
        end = 1.5 * u[:, cell] - 0.5 * u[:, beside]
        assert p1[0, node] == pytest.approx(-0.5 * sim.rho * 2.0 * end @ sim.Mh @ end, rel=1e-12)
        assert p1[0, node] < 0
    static = FreeBoundary(pr, num, replace(opts, epsilon_boundary="static"))
    for _ in static.advance(60):
        pass
    assert static.observe()["pressure_pa"][0] == pytest.approx(sim.problem.ends[0].pressure(np.array([60 * 2e-3]))[0])
