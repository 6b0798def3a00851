"""The consistent epsilon-correction: a coupled system (eta10, p10, v10) with the convective
forcing as its only source, its own mass balance and every end's law without forcing."""

import math

import numpy as np
import pytest
from helpers import fluid, quiet_start, sine, vessel
from test_ends import _flow_windkessel

from pipeline.model import FlowEnd, FourierPressure, ModelOptions, Numerics, Problem, ResistanceEnd, Simulation
from pipeline.model.axial import AxialGrid
from pipeline.model.coupled import CoupledSystem
from pipeline.model.ends import BoundEnd
from pipeline.model.periodic import periodic_state
from pipeline.model.radial import radial_basis
from pipeline.model.stepping import coupled_data, step_block


def _steady_system(nz=16, nr=9):
    """The operator of a synthetic tube with a flow inlet (Q = 0, the law without forcing) and
    a resistance outlet."""
    v, f = vessel(), fluid(viscosity_pa_s=0.05)
    R, L, dt = v.radius_m, v.length_m, 1e-2
    ends = (FlowEnd(FourierPressure(1.0), "inlet"), ResistanceEnd(3e7))
    bound = tuple(BoundEnd(e, dt, 0.5) for e in ends)
    ax, rad = AxialGrid(L, nz), radial_basis("spectral", R, nr, True)
    rho, mu = f.density_kg_m3, f.viscosity_pa_s
    sysm = CoupledSystem(v.stiffness_pa_m, 0.0, R, rho, mu, ax, rad, dt, "second-order", bound)
    return sysm, bound, R, L, f.viscosity_pa_s


def test_a_steady_source_is_balanced_by_its_own_pressure_exactly():
    """A momentum source f = F (r/R)^2, uniform in z, in a tube closed to flow at the inlet
    (Q10 = 0) and ending in a resistance: at the steady state the net flow is zero, so the
    pressure balances the source's mean, dp/dz = F/3, p(L) = R_out Q(L) = 0, and the profile is
    the recirculating v = F (R^4 - r^4)/(16 mu R^2) - F (R^2 - r^2)/(12 mu), eta = p/C. The
    spectral profile (degree 2 in r^2) and the linear pressure are exact on the grid, so the
    periodic solve of constant data (its mean harmonic) meets it to round-off; without its
    pressure (the paper's (5.6)) the same source would drive the flow pi F R^4/(24 mu)."""
    sysm, bound, R, L, mu = _steady_system()
    rad, ax = sysm.radial, sysm.axial
    F = 50.0  # Pa/m
    steps = 8
    f_nodes = F * (rad.r / R) ** 2
    load = np.broadcast_to(rad.full_mass_matvec(f_nodes)[None, :, None], (steps, rad.n_free, ax.n_cells)).copy()
    offs = np.zeros((steps, 2))
    data = coupled_data(sysm, np.zeros((steps, 2)), np.zeros((steps, 2)), b_ends=offs, load=load)
    sol = periodic_state(sysm, data, ("levels", np.zeros((steps, 2))))
    r = rad.r[: rad.n_free]
    v_exact = F * (R**4 - r**4) / (16 * mu * R**2) - F * (R**2 - r**2) / (12 * mu)
    scale = np.abs(v_exact).max()
    assert np.abs(sol.vel - v_exact[:, None]).max() < 1e-10 * scale
    assert np.abs(sysm.flow(sol.vel)).max() < 1e-12 * math.pi * F * R**4 / (24 * mu)
    p_exact = F / 3 * (ax.z - L)
    assert np.abs(sysm.C * sol.eta - p_exact).max() < 1e-10 * np.abs(p_exact).max()
    # the scheme holds it: one step from the steady state stays there
    eta = np.asfortranarray(sol.eta[:, None].copy())
    vel, _ = step_block(sysm, eta, np.asfortranarray(sol.vel), data.part(0, 1), 1, states=np.zeros((2, 1)))
    assert np.abs(vel - sol.vel).max() < 1e-10 * scale
    assert np.abs(eta[:, 0] - sol.eta).max() < 1e-10 * np.abs(sol.eta).max()


def _num(dt=5e-3, duration=2.0, start="periodic"):
    return Numerics(duration, 16, 13, dt, dt, duration, 0.0, start=start)


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_the_total_meets_the_inflow_and_conserves_mass_where_the_paper_correction_does_not(wall):
    pr = _flow_windkessel(wall=wall)
    out = {}
    for corr in (("delta", "epsilon"), ("delta", "epsilon-paper"), ("epsilon",)):
        # one period: on the periodic state from the start, it is the period the balances judge
        res = Simulation(pr, _num(duration=1.0), ModelOptions(corr)).run()
        out[corr] = res
    for corr in (("delta", "epsilon"), ("epsilon",)):
        ver = out[corr].verification
        assert abs(ver["mass_balance"]) < 1e-12, ver
        assert ver["flow_end_residual"] < 1e-12, ver
        assert np.abs(out[corr].probes["eta10_mid_m"]).max() > 0
    paper = out[("delta", "epsilon-paper")].verification
    # the metrics can fail: (5.6) adds a flow of its own at the inlet and across the tube
    assert abs(paper["mass_balance"]) > 1e-4 and paper["flow_end_residual"] > 1e-3, paper


def test_mass_balance_holds_from_rest_and_converges_with_douglas_rachford():
    """From rest, Crank-Nicolson: round-off. Douglas-Rachford's mass equation carries the wave
    step's flow, not the level velocity's, so the level-flow balance is its O(dt) splitting
    error (the zeroth order's alike): it halves with the step, where (5.6)'s does not."""
    pr = _flow_windkessel(wall=1e3, quiet=True)
    # one cycle of the 2 Hz inflow, the start-up's own (the balance judges the last cycle):
    # ratios 0.495 and 0.69 (over the second cycle, 1 s from rest, 0.496 and 1.89; 0.498 and
    # 1.22 at 2.5 and 1.25 ms), both well outside the other's band of 0.05 about one half
    res = Simulation(pr, _num(dt=2.5e-3, duration=0.5, start="rest"), ModelOptions(("delta", "epsilon"))).run()
    assert abs(res.verification["mass_balance"]) < 1e-12 and res.verification["flow_end_residual"] < 1e-12
    for corr, converges in ((("delta", "epsilon"), True), (("delta", "epsilon-paper"), False)):
        mb = [
            Simulation(pr, _num(dt=dt, duration=0.5, start="rest"), ModelOptions(corr, "douglas-rachford"))
            .run()
            .verification["mass_balance"]
            for dt in (5e-3, 2.5e-3)
        ]
        assert (abs(mb[1] / mb[0] - 0.5) < 0.05) == converges, (corr, mb)


def test_the_douglas_rachford_correction_converges_to_the_crank_nicolson_one():
    pr = Problem(vessel(young_modulus_pa=2e5), fluid(), quiet_start(1500.0, 2.0), quiet_start(1000.0, 2.0))
    ref = Simulation(pr, Numerics(0.5, 16, 13, 5e-4, 4e-3, 0.5, 0.0), ModelOptions(("epsilon",))).run()
    errs = []
    for dt in (2e-3, 1e-3):
        res = Simulation(pr, Numerics(0.5, 16, 13, dt, 4e-3, 0.5, 0.0), ModelOptions(("epsilon",), "douglas-rachford"))
        q = res.run().probes["eta10_mid_m"]
        errs.append(np.abs(q - ref.probes["eta10_mid_m"]).max() / np.abs(ref.probes["eta10_mid_m"]).max())
    assert errs[1] < 0.6 * errs[0] and errs[1] < 0.1, errs


def test_total_pressure_end_condition_gives_the_dynamic_pressure_its_o_epsilon_part():
    """epsilon_boundary = "total": at a pressure end p10 = -rho <v00^2>/2, so the total end
    pressure is the given one minus the dynamic pressure of the zeroth order's profile there."""
    pr = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    num = Numerics(1.0, 16, 13, 1e-2, 1e-2, 1.0, 0.0, start="periodic")
    static = Simulation(pr, num, ModelOptions(("epsilon",))).run()
    sim = Simulation(pr, num, ModelOptions(("epsilon",), epsilon_boundary="total"))
    total = sim.run()
    assert np.allclose(static.probes["pressure_inlet_pa"], pr.inlet.pressure(static.time_s), atol=1e-9)
    lv = sim.current()
    rad = sim.radial
    v_end = rad.full(1.5 * lv.vel0[:, 0] - 0.5 * lv.vel0[:, 1])
    # <v^2> = (2/R^2) int v^2 r dr of the P1 profile (this Numerics' radial basis), by a fine quadrature
    rs = np.linspace(0.0, rad.R, 200001)
    mean_sq = 2.0 / rad.R**2 * np.trapezoid(np.interp(rs, rad.r, v_end) ** 2 * rs, rs)
    rho = pr.fluid.density_kg_m3
    want = float(pr.inlet.pressure(np.array([total.time_s[-1]]))[0]) - 0.5 * rho * mean_sq
    assert total.probes["pressure_inlet_pa"][-1] == pytest.approx(want, rel=1e-6)
    assert abs(total.verification["mass_balance"]) < 1e-12


def test_options_refuse_both_epsilon_kinds_and_an_unknown_end_condition():
    from pipeline.model import ParameterError

    with pytest.raises(ParameterError, match="at most one"):
        ModelOptions(("epsilon", "epsilon-paper"))
    with pytest.raises(ParameterError, match="epsilon_boundary"):
        ModelOptions(("epsilon",), epsilon_boundary="dynamic")


def test_the_mass_balance_taken_in_batches_is_the_level_by_level_one(monkeypatch):
    """The balance's flows, volumes and norms are computed for a batch of levels at once
    (:meth:`CycleBalance.flush`): batches of one level, of seven (a batch boundary inside every
    window), and of the default size give the same mass balance and profile sizes, also where
    a periodic run forgets the levels older than its last two cycles."""
    from pipeline.model.balance import CycleBalance

    pr = _flow_windkessel(wall=1e3)
    runs = {}
    for batch in (1, 7, CycleBalance.BATCH_LEVELS):
        monkeypatch.setattr(CycleBalance, "BATCH_LEVELS", batch)
        num = Numerics(3.0, 16, 13, 5e-3, 5e-3, 0.1, 0.0, start="rest", periodic_tolerance=1e-3)
        runs[batch] = Simulation(pr, num, ModelOptions(("delta", "epsilon"))).run()
    one = runs[1]
    assert one.verification["mass_balance"] is not None and abs(one.verification["mass_balance"]) < 1e-12
    assert one.regime["corrections"]["epsilon"]["profile"] > 0
    for res in runs.values():
        assert res.verification["mass_balance"] == pytest.approx(one.verification["mass_balance"], abs=1e-15)
        for part in ("delta", "epsilon"):
            assert res.regime["corrections"][part]["profile"] == pytest.approx(
                one.regime["corrections"][part]["profile"], rel=1e-13
            )
