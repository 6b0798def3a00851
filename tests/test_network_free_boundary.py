"""The free-boundary problem (4.17) on a network (pipeline.model.network_free_boundary): the
one-vessel network is the single vessel's free boundary to round-off for every end
condition (pressure, flow, resistance, Windkessel), mass is conserved at a junction to
round-off, a vessel split at a junction is the unsplit vessel (to round-off on one grid, at
order two where the two grids differ), a small forcing reproduces the expansion's network (the
zeroth order to O(amplitude) relative, with the δ-correction to O(amplitude²)), a taper's
steady state is the moving domain's Poiseuille at order two, and the periodic start shoots on
the whole network's one-period map to its tolerance. Every parameter set is synthetic (the
bifurcation borrows benchmark 4's sizes, one iliac narrowed so that the junction is
asymmetric)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import assert_identical, fit_order, fluid, quiet_start, vessel
from test_network import _taper, one_vessel_ends

from pipeline.model import (
    FlowEnd,
    Fluid,
    FourierPressure,
    FreeBoundary,
    ModelOptions,
    Numerics,
    ParameterError,
    PressureEnd,
    Problem,
    Vessel,
    WindkesselEnd,
    make_network_simulation,
)
from pipeline.model.network import NetworkProblem, Segment
from pipeline.model.network_free_boundary import NetworkFreeBoundary
from pipeline.model.network_simulation import NetworkSimulation

P_REF = 9466.667
FB = ModelOptions((), formulation="free-boundary")


def bifurcation(flow, wall_viscosity=0.0) -> NetworkProblem:
    """An aorta splitting into two iliacs of different radii with Windkessels."""
    f = Fluid(1060.0, 4e-3)
    kw = dict(poisson_ratio=0.5, wall_viscosity_pa_s=wall_viscosity, reference_pressure_pa=P_REF, prestress_term=False)
    aorta = Vessel(0.0086, 0.086, 1.032e-3, 5e5, **kw)
    iliac = Vessel(0.006, 0.085, 0.72e-3, 7e5, **kw)
    wk = WindkesselEnd(6.8123e7, 3.6664e-10, 3.1013e9)
    return NetworkProblem(
        (
            Segment("aorta", aorta, None, inlet=FlowEnd(flow, "inlet")),
            Segment("iliac_1", iliac, "aorta", outlet=wk),
            Segment("iliac_2", replace(iliac, radius_m=0.0055), "aorta", outlet=wk),
        ),
        f,
    )


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(float(np.abs(b).max()), 1e-300))


@pytest.mark.parametrize(
    "ends, law, corrections",
    [
        (("pressure", "pressure", 0.0), "deformed", ()),
        (("flow", "windkessel", 50.0), "deformed", ()),
        (("pressure", "resistance", 0.0), "deformed", ()),
        (("pressure", "flow", 50.0), "deformed", ()),
        (("flow", "windkessel", 50.0), "linear", ()),
        (("pressure", "pressure", 0.0), "deformed", ("epsilon",)),
        (("flow", "windkessel", 50.0), "deformed", ("epsilon",)),
        (("pressure", "resistance", 0.0), "deformed", ("epsilon",)),
        (("pressure", "flow", 50.0), "deformed", ("epsilon",)),
        (("flow", "windkessel", 50.0), "linear", ("epsilon",)),
        (("pressure", "pressure", 0.0), "deformed", ("epsilon", "total")),
    ],
)
def test_one_vessel_network_is_the_single_free_boundary(ends, law, corrections):
    # with ["epsilon"] the consistent correction too: its convective load, its pressure's
    # solve, its ends without forcing and its level relations (and epsilon_boundary = "total")
    kind_in, kind_out, visc = ends
    v, f = vessel(wall_viscosity_pa_s=visc), fluid()
    inlet, outlet = one_vessel_ends(kind_in, kind_out)
    num = Numerics(0.5, 16, 10, 0.005, 0.005, 0.25, 0.0, start="rest", radial_basis="spectral")
    opt = replace(FB, pressure_law=law, corrections=corrections[:1])
    if "total" in corrections:
        opt = replace(opt, epsilon_boundary="total")
    one = FreeBoundary(Problem(v, f, inlet, outlet), num, opt).run()
    net = NetworkProblem((Segment("tube", v, None, inlet=inlet, outlet=outlet),), f)
    net_run = make_network_simulation(net, num, {"tube": 16}, opt).run()
    res = net_run.vessels["tube"]
    # the same arithmetic in another order (a sparse LU for the tridiagonal solve): round-off
    # (the correction's own columns, 1e-3 of the zeroth order's, measured 8.8e-13)
    for c, x in one.probes.items():
        assert _rel(res.probes[c], x) < 1e-12, c
    for name in ("vz_mid_m_s", "eta_field_m", "pressure_field_pa", "vz_field_m_s", "r_mid_m"):
        assert _rel(getattr(res, name), getattr(one, name)) < 1e-12, name
    for name in ("vr_mid_m_s", "vr_field_m_s"):  # difference quotients of the velocities
        assert _rel(getattr(res, name), getattr(one, name)) < 1e-10, name
    assert np.array_equal(res.probes["eta_inlet_m"], res.eta_zt_m[:, 0])
    if corrections:  # the correction is there and what the single vessel verifies holds
        assert np.abs(one.probes["eta10_mid_m"]).max() > 1e-4 * np.abs(one.probes["eta00_mid_m"]).max()
        assert abs(net_run.verification["mass_balance"]) < 1e-12
        if "flow" in (kind_in, kind_out):
            assert net_run.verification["flow_end_residual"] == 0.0


@pytest.mark.parametrize(
    "wall_viscosity, corrections", [(0.0, ()), (30.0, ()), (0.0, ("epsilon",)), (30.0, ("epsilon",))]
)
def test_mass_is_conserved_at_the_junction_to_round_off(wall_viscosity, corrections):
    # a flow into the aorta split by the junction between two unequal iliacs (delta ~ 0.06);
    # with ["epsilon"] every check is on the total (zeroth order + consistent correction)
    pr = bifurcation(quiet_start(1e-5), wall_viscosity)
    num = Numerics(0.5, 16, 10, 0.005, 0.005, 0.25, 0.0, start="rest", radial_basis="spectral")
    sim = NetworkFreeBoundary(pr, num, {n: 16 for n in pr.names}, replace(FB, corrections=corrections))
    res = sim.run()
    a, b, c = (res.vessels[n].probes for n in pr.names)
    q = a["flow_outlet_m3_s"]
    assert np.abs(q - b["flow_inlet_m3_s"] - c["flow_inlet_m3_s"]).max() < 1e-14 * np.abs(q).max()
    assert res.verification["junction_mass_balance"] < 1e-14
    # pressure continuous: every member's end shows the junction's one pressure
    assert np.array_equal(a["pressure_outlet_pa"], b["pressure_inlet_pa"])
    assert np.array_equal(a["pressure_outlet_pa"], c["pressure_inlet_pa"])
    # and the members' walls their own displacement (the iliacs differ from the aorta)
    assert _rel(b["eta_inlet_m"], a["eta_outlet_m"]) > 1e-2
    # every vessel's volume balances its end flows over the steps to the solves' tolerance
    assert res.verification["mass_balance"] < 1e-11
    assert res.vessels["aorta"].regime["delta"] == pytest.approx(0.06, abs=0.02)
    assert "grid_oscillation" in res.vessels["iliac_2"].regime
    assert res.verification["flow_end_residual"] == 0.0  # the aorta's flow inlet, by its law
    if corrections:  # the correction is there (its size measured), and is what moved the checks
        assert np.abs(a["eta10_mid_m"]).max() > 1e-3 * np.abs(a["eta00_mid_m"]).max()
        assert res.vessels["aorta"].regime["corrections"]["epsilon"]["profile"] > 0.01


def test_a_vessel_split_at_a_junction_is_the_unsplit_vessel():
    v, f = vessel(wall_viscosity_pa_s=30.0), fluid()
    inlet = PressureEnd(quiet_start(2000.0), "inlet")
    outlet = WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    whole_pr = NetworkProblem((Segment("whole", v, None, inlet=inlet, outlet=outlet),), f)

    def split(frac: float) -> NetworkProblem:
        a = Vessel(**{**v.__dict__, "length_m": v.length_m * frac})
        b = Vessel(**{**v.__dict__, "length_m": v.length_m * (1 - frac)})
        return NetworkProblem((Segment("a", a, None, inlet=inlet), Segment("b", b, "a", outlet=outlet)), f)

    def run(pr, cells, dt):
        num = Numerics(0.4, 16, 8, dt, 0.04, 0.4, 0.0, start="rest", radial_basis="spectral")
        return NetworkFreeBoundary(pr, num, cells, FB).run()

    # at the middle on one grid: the junction's two half volumes are an interior node's volume
    # (the unsplit run is the quarter study's first level: 16 cells, 5 ms)
    w = run(whole_pr, {"whole": 16}, 0.005).vessels["whole"]
    unsplit = {8: w}
    parts = run(split(0.5), {"a": 8, "b": 8}, 0.005).vessels
    joined = np.concatenate([parts["a"].eta_zt_m, parts["b"].eta_zt_m[:, 1:]], axis=1)
    assert _rel(joined, w.eta_zt_m) < 1e-10
    assert _rel(parts["a"].probes["pressure_outlet_pa"], w.probes["pressure_mid_pa"]) < 1e-10
    assert _rel(parts["b"].probes["windkessel_pressure_pa"], w.probes["windkessel_pressure_pa"]) < 1e-10
    # at a quarter, the daughter's cells twice the parent's: another discretisation of the same
    # vessel, whose difference from the unsplit one vanishes at order two in the grid
    diffs, ns = [], [8, 16, 32]
    for n in ns:
        dt = 0.04 / n
        w = unsplit[n] if n in unsplit else run(whole_pr, {"whole": 2 * n}, dt).vessels["whole"]
        parts = run(split(0.25), {"a": n // 2, "b": 3 * n // 4}, dt).vessels
        eta_w = w.eta_zt_m[:, n // 2]  # the node at a quarter of the length
        diffs.append(_rel(parts["a"].probes["eta_outlet_m"], eta_w))
    assert diffs[-1] < 2e-3
    assert fit_order(ns, diffs) == pytest.approx(-2.0, abs=0.25)


def test_a_vessel_split_at_its_middle_is_the_unsplit_one_with_the_epsilon_correction():
    # the zeroth order to round-off (the correction does not act back); the correction to the
    # truncation error of its one-sided dv/dz at the junction's two cells (within each vessel,
    # as the expansion's network: the profile is not continuous where a junction's section
    # changes), which falls at order three: measured 1.3e-6 and 1.7e-7 with eta10 1.4 % of eta
    v, f = vessel(wall_viscosity_pa_s=30.0), fluid()
    inlet = PressureEnd(quiet_start(2000.0), "inlet")
    outlet = WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    half = Vessel(**{**v.__dict__, "length_m": v.length_m / 2})
    opts = replace(FB, corrections=("epsilon",))
    errors = []
    for n in (16, 32):
        num = Numerics(0.4, 16, 8, 0.08 / n, 0.04, 0.4, 0.0, start="rest", radial_basis="spectral")
        whole = NetworkProblem((Segment("whole", v, None, inlet=inlet, outlet=outlet),), f)
        w = NetworkFreeBoundary(whole, num, {"whole": n}, opts).run().vessels["whole"]
        split = NetworkProblem((Segment("a", half, None, inlet=inlet), Segment("b", half, "a", outlet=outlet)), f)
        parts = NetworkFreeBoundary(split, num, {"a": n // 2, "b": n // 2}, opts).run().vessels
        a, b = parts["a"].probes, parts["b"].probes
        joined = np.concatenate([parts["a"].eta_zt_m, parts["b"].eta_zt_m[:, 1:]], axis=1)
        errors.append(max(_rel(joined, w.eta_zt_m), _rel(a["pressure_outlet_pa"], w.probes["pressure_mid_pa"])))
        assert _rel(b["windkessel_pressure_pa"], w.probes["windkessel_pressure_pa"]) < 1e-10  # the zeroth order's
        assert np.abs(w.probes["eta10_mid_m"]).max() > 1e-2 * np.abs(w.probes["eta_mid_m"]).max()
    assert errors[0] < 3e-6 and np.log2(errors[0] / errors[1]) > 2.5, errors


def test_the_networks_epsilon_correction_is_the_expansions_to_o_delta_and_quadratic_in_the_forcing():
    # the free boundary's consistent correction is linearised about its own moving domain, the
    # expansion's about the radius R: they differ by O(delta) relative (measured on the
    # bifurcation at delta = 0.10 / 0.05: 0.85 / 0.49 delta in Q10, 5.3 / 5.7 delta in eta10), and
    # each is the convection's response, quadratic in the forcing's amplitude
    num = Numerics(0.5, 16, 10, 0.005, 0.005, 0.5, 0.0, start="rest", radial_basis="spectral")
    amps, diffs, sizes, deltas = [1.6e-5, 8e-6], [], [], []
    for amp in amps:
        pr = bifurcation(quiet_start(amp), 30.0)
        cells = {n: 16 for n in pr.names}
        fb = NetworkFreeBoundary(pr, num, cells, replace(FB, corrections=("epsilon",))).run()
        ex = NetworkSimulation(pr, num, cells, ModelOptions(("epsilon",))).run()
        diffs.append(
            [
                max(_rel(fb.vessels[n].probes[c], ex.vessels[n].probes[c]) for n in pr.names)
                for c in ("flow10_mid_m3_s", "eta10_mid_m")
            ]
        )
        sizes.append(max(np.abs(fb.vessels[n].probes["eta10_mid_m"]).max() for n in pr.names))
        deltas.append(fb.vessels["aorta"].regime["delta"])
    for k in range(2):  # O(delta): halving the amplitude (and delta) about halves the difference
        assert fit_order(amps, [d[k] for d in diffs]) == pytest.approx(1.0, abs=0.25)
        assert diffs[-1][k] < 7 * deltas[-1]
    assert fit_order(amps, sizes) == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize("law", ["linear", "deformed"])
def test_a_small_forcing_reproduces_the_expansions_network(law):
    # the expansion is the free boundary's expansion in delta (its discrete linearisation is
    # the expansion's scheme): the zeroth order differs from it by O(delta) relative, with the
    # delta-correction by O(delta^2), at every site of every vessel
    num = Numerics(0.5, 16, 10, 0.005, 0.005, 0.5, 0.0, start="rest", radial_basis="spectral")
    amps = [1.6e-5, 4e-6, 1e-6]
    zeroth, delta = [], []
    cols = ("pressure_mid_pa", "flow_mid_m3_s", "eta_mid_m", "pressure_outlet_pa", "flow_inlet_m3_s")
    for amp in amps:
        pr = bifurcation(quiet_start(amp))
        cells = {n: 16 for n in pr.names}
        fb = NetworkFreeBoundary(pr, num, cells, replace(FB, pressure_law=law)).run()
        for out, corr in ((zeroth, ()), (delta, ("delta",))):
            ex = NetworkSimulation(pr, num, cells, ModelOptions(corr, pressure_law=law)).run()
            out.append(max(_rel(fb.vessels[n].probes[c], ex.vessels[n].probes[c]) for n in pr.names for c in cols))
    assert fit_order(amps, zeroth) == pytest.approx(1.0, abs=0.1)
    assert fit_order(amps, delta) == pytest.approx(2.0, abs=0.15)
    assert delta[-1] < 1e-4


def _periodic_case():
    pr = bifurcation(FourierPressure(1.0, 5e-6, (-4e-6,), (2e-6,)), wall_viscosity=30.0)
    num = Numerics(2.0, 8, 8, 0.01, 0.01, 1.0, 0.0, start="periodic", periodic_tolerance=1e-8, radial_basis="spectral")
    return pr, num, {n: 8 for n in pr.names}


@pytest.fixture(scope="module")
def dense_shooting():
    """The bifurcation's periodic start by the dense shooting (its state vector taken before
    the run steps on from it, the levels kept for the run to replay) and its run: one shooting
    for the tests that read it."""
    from pipeline.model import shooting

    pr, num, cells = _periodic_case()
    sim = NetworkFreeBoundary(pr, num, cells, FB)
    state = shooting._State(sim)
    start = state.get().copy()
    kept = len(sim._replay or [])
    return sim, state, start, kept, sim.run()


def test_periodic_start_shoots_on_the_networks_one_period_map(dense_shooting):
    res = dense_shooting[-1]
    shot = res.periodicity["shooting"]
    assert shot["converged"] and shot["residual"] < 1e-8 and shot["method"] == "newton-anderson"
    assert shot["jacobian_steps"] > 0 and shot["steps_per_period"] == 100
    # the run stepped from it repeats its cycle (the probes' change relative to their ranges)
    assert res.periodicity["change"]["max"] < 1e-7 and res.periodicity["met"]
    assert res.verification["junction_mass_balance"] < 1e-12


def test_the_matrix_free_shooting_reaches_the_dense_shootings_periodic_state(monkeypatch, dense_shooting):
    # beyond DENSE_UNKNOWNS the periodic start iterates on the period map alone (Anderson, no
    # linearisation steps): on a small network forced to it, the state it returns is the dense
    # shooting's to the tolerance (both are within residual/(1 - 0.64) of the fixed point, the
    # slowest mode 0.64 a period; measured 6e-9 to 1e-8 relative per block; with the
    # epsilon-correction, not run here, 12 periods and 2.6e-8)
    from pipeline.model import shooting

    pr, num, cells = _periodic_case()
    dense, a, xa, _, _ = dense_shooting
    monkeypatch.setattr(shooting, "DENSE_UNKNOWNS", 10)
    free = NetworkFreeBoundary(pr, num, cells, FB)
    assert dense.shooting is not None and dense.shooting.method == "newton-anderson"
    assert free.shooting is not None and free.shooting.method == "anderson" and free.shooting.converged
    assert free.shooting.jacobian_steps == 0 and free.shooting.residual < 1e-8
    assert free.shooting.summary(1e-8)["method"] == "anderson"
    b = shooting._State(free)
    xb = b.get()
    for i, n in enumerate(a.sizes):
        if n:
            block = a.block(xa, i)
            assert np.abs(b.block(xb, i) - block).max() < 1e-7 * np.abs(block).max(), i


def test_periodic_start_with_the_epsilon_correction_shoots_it_with_the_zeroth_order():
    # the shooting linearises the correction's eta1, v1 and ends with the zeroth order (measured
    # 5 periods + 198 steps to 1e-8 from the expansion's corrected orbit); the total repeats its cycle
    pr, num, cells = _periodic_case()
    sim = NetworkFreeBoundary(pr, num, cells, replace(FB, corrections=("epsilon",)))
    assert sim.shooting is not None and sim.shooting.converged
    assert np.abs(sim.state10.eta).max() > 0 and np.abs(sim.v10).max() > 0
    res = sim.run()
    assert res.periodicity["change"]["max"] < 1e-7 and res.periodicity["met"]
    assert res.verification["junction_mass_balance"] < 1e-12 and abs(res.verification["mass_balance"]) < 1e-12
    assert np.abs(res.vessels["aorta"].probes["flow10_mid_m3_s"]).max() > 0


def test_what_the_network_free_boundary_refuses():
    pr = bifurcation(quiet_start(1e-5))
    cells = {n: 8 for n in pr.names}
    num = Numerics(0.1, 8, 8, 0.01, 0.01, 0.1, 0.0, start="rest", radial_basis="spectral")
    with pytest.raises(ParameterError, match="junction"):  # (4.26): no pressure, no junction law
        NetworkFreeBoundary(pr, num, cells, replace(FB, corrections=("epsilon-paper",)))
    with pytest.raises(ParameterError, match="convective"):
        NetworkFreeBoundary(replace(pr, junction="total-pressure"), num, cells, FB)
    with pytest.raises(ParameterError, match="spectral"):
        NetworkFreeBoundary(pr, replace(num, radial_basis="p1"), cells, FB)
    with pytest.raises(ParameterError, match="periodic_tolerance"):
        NetworkFreeBoundary(pr, replace(num, start="periodic"), cells, FB)
    with pytest.raises(ParameterError, match="make_network_simulation"):
        NetworkSimulation(pr, num, cells, FB)


def test_the_schur_and_the_sparse_lu_paths_of_the_newton_solve_agree(monkeypatch):
    # big networks (more junctions and flux ends than _ChainSolver.DENSE_MAX) factor the
    # whole tree by SuperLU: the same system, so the same steps to round-off
    from pipeline.model import network_free_boundary as nfb

    pr = bifurcation(quiet_start(1e-5), 30.0)
    num = Numerics(0.2, 8, 8, 0.005, 0.005, 0.2, 0.0, start="rest", radial_basis="spectral")
    cells = {n: 8 for n in pr.names}
    dense = NetworkFreeBoundary(pr, num, cells, FB).run()
    monkeypatch.setattr(nfb._ChainSolver, "DENSE_MAX", 0)
    lu = NetworkFreeBoundary(pr, num, cells, FB).run()
    for n in pr.names:
        for c in ("pressure_mid_pa", "flow_inlet_m3_s", "eta_outlet_m", "pressure_inlet_pa"):
            assert _rel(lu.vessels[n].probes[c], dense.vessels[n].probes[c]) < 1e-12, (n, c)


@pytest.mark.parametrize("law", ["linear", "deformed"])
def test_a_tapered_vessel_has_the_exact_steady_state_of_the_moving_domain(law):
    """Steady flow Q through a linear taper into a resistance: Poiseuille in every section of
    the deformed radius a(z) = R(z) + η(p(z), z), dp/dz = −8μQ/(π a⁴), p(L) = R_out Q, the wall
    law's η at the node's own R and C0; the periodic start (shooting) reaches it."""
    import math

    from scipy.integrate import solve_ivp

    Q, R_out = 5e-6, 2e9
    pr = _taper(Q, R_out)
    seg, mu = pr.segments[0], pr.fluid.viscosity_pa_s
    L = seg.vessel.length_m

    def radius(z: float, p: float) -> float:
        R, C0, _ = seg.at(np.array([z / L]))
        r, c = float(R[0]), float(C0[0])
        return r + (p / c if law == "linear" else p * r / (c * r - p))

    sol = solve_ivp(lambda z, p: [-8 * mu * Q / (math.pi * radius(z, p[0]) ** 4)], (L, 0.0), [R_out * Q], rtol=1e-12)
    exact = float(sol.y[0, -1])
    rigid = R_out * Q + 8 * mu * Q / math.pi * L * (1 / 0.006**3 - 1 / 0.003**3) / (3 * (0.003 - 0.006))
    errors = []
    # 5 radial nodes: Poiseuille's parabola is in the spectral basis, so the error is the axial
    # grid's alone (measured 8.5e-3, 2.2e-3, 5.4e-4 with 5 nodes as with 9, to 3e-8 relative)
    for nz in (8, 16, 32):
        num = Numerics(0.1, nz, 5, 0.05, 0.05, 0.1, 0.0, start="periodic", periodic_tolerance=1e-11)
        num = replace(num, radial_basis="spectral")
        res = NetworkFreeBoundary(pr, num, {"taper": nz}, replace(FB, pressure_law=law)).run()
        probes = res.vessels["taper"].probes
        assert np.allclose(probes["flow_outlet_m3_s"], Q, rtol=1e-9)
        errors.append(abs(probes["pressure_inlet_pa"][0] - exact) / (exact - R_out * Q))
    # the wall's deformation matters here: the rigid taper's drop is off by far more than the error
    assert abs(rigid - exact) / (exact - R_out * Q) > 20 * errors[-1]
    assert errors[-1] < 1e-3 and fit_order([8, 16, 32], errors) == pytest.approx(-2.0, abs=0.1)


def test_the_steps_run_with_one_blas_thread_and_restore_the_count():
    # the network free boundary's steps are small matrices into many cells: OpenBLAS's threads
    # cost more than they give there (ADAN56: 2.16 -> 0.47 s for 20 steps), so a step runs with
    # one and puts the count back (a no-op where NumPy's OpenBLAS is not found)
    from pipeline.model import threads

    lib = threads._openblas()
    if not lib:
        pytest.skip("no OpenBLAS thread setter in this NumPy")
    setter, getter = lib
    before = getter()
    setter(2)
    try:
        seen = []
        with threads.one_blas_thread():
            seen.append(getter())
        assert seen == [1] and getter() == 2
    finally:
        setter(before)


@pytest.mark.parametrize("tree", ["one", "bifurcation", "two-junctions", "three-in-a-row", "dirichlet"])
def test_the_chain_solver_is_the_sparse_solve_of_the_tree_matrix(tree):
    # _ChainSolver eliminates the vessels' chains and solves the junctions' Schur complement
    # (a scalar for one junction; Cholesky for more, with vessels joining two): against
    # SuperLU on the assembled matrix of the network's pressure unknowns
    from scipy.sparse.linalg import spsolve

    from pipeline.model.network_free_boundary import _ChainSolver
    from pipeline.model.network_operator import NetworkOperator

    ves = vessel()
    wk = WindkesselEnd(6.8123e7, 3.6664e-10, 3.1013e9)
    inlet, outlet = FlowEnd(FourierPressure(1.0), "inlet"), PressureEnd(FourierPressure(1.0), "outlet")
    parents = {
        "one": {"a": None},
        "bifurcation": {"a": None, "b": "a", "c": "a"},
        "two-junctions": {"a": None, "b": "a", "c": "a", "d": "b", "e": "b"},
        "three-in-a-row": {"a": None, "b": "a", "c": "b", "d": "c"},
        "dirichlet": {"a": None, "b": "a", "c": "a"},
    }[tree]
    leaves = [n for n in parents if n not in parents.values()]
    segs = tuple(
        Segment(
            n,
            ves,
            par,
            inlet=(PressureEnd(FourierPressure(1.0)) if tree == "dirichlet" else inlet) if par is None else None,
            outlet=(outlet if tree == "dirichlet" and n == leaves[0] else wk) if n in leaves else None,
        )
        for n, par in parents.items()
    )
    cells = {n: 2 * (i % 3) + 2 for i, n in enumerate(parents)}
    op = NetworkOperator(NetworkProblem(segs, fluid()), cells, 6, "spectral", 1e-3)
    nb, solver = op.num, _ChainSolver(op)
    rng = np.random.default_rng(len(tree))
    y = np.array([b.Y for _, _, b in op.flux_ends], dtype=float)
    for _ in range(5):
        cond = rng.uniform(0.5, 2.0, nb.n_cells)
        store = rng.uniform(0.1, 1.0, nb.n_nodes)
        res = rng.normal(size=nb.n_nodes)
        diag = store.copy()
        diag[nb.left] += cond
        diag[nb.right] += cond
        diag[op.flux_nodes] += y
        out = solver.solve(res, diag, cond)
        act = np.nonzero(nb.pid < nb.n_active)[0]
        rhs = np.bincount(nb.pid[act], -res[act], minlength=nb.n_active)
        ref = spsolve(op._active(op._sources(store, cond, y)), rhs)
        assert np.abs(out[act] - ref[nb.pid[act]]).max() <= 1e-12 * np.abs(ref).max()
        assert np.all(out[op.dir_nodes] == 0.0)


def test_the_runs_first_period_replays_the_shootings_last_as_stepping_it_again_would(monkeypatch, dense_shooting):
    # as on one vessel (tests/test_shooting.py): the run's first period restores the levels of
    # the shooting's last period, so the run is the one that steps them again, exactly
    from pipeline.model import shooting

    pr, num, cells = _periodic_case()
    monkeypatch.setattr(shooting, "REPLAY_BYTES", 0)
    stepped = NetworkFreeBoundary(pr, num, cells, FB)
    assert stepped._replay is None and dense_shooting[3] == 100
    assert_identical(dense_shooting[-1], stepped.run())
