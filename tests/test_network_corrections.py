"""The δ- and consistent ε-corrections on a network (pipeline.model.network_corrections): the
one-vessel network is the single vessel's corrected run, a vessel split at a junction is the
unsplit vessel (δ to round-off; ε to the truncation error of the one-sided ∂v/∂z at the
junction's cells, which falls at order 3), each correction's junction conserves its flow and
shares its pressure to round-off, the corrected total's mass balance and flow-end residual
are round-off, and the periodic start is the orbit of the corrected scheme. Every parameter
set is synthetic."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import fluid, quiet_start, vessel
from test_network import bifurcation

from pipeline.model import (
    FlowEnd,
    FourierPressure,
    ModelOptions,
    Numerics,
    ParameterError,
    PressureEnd,
    Problem,
    Simulation,
    Vessel,
    WindkesselEnd,
)
from pipeline.model.network import NetworkProblem, Segment
from pipeline.model.network_simulation import NetworkSimulation

CASES = [
    (("delta",), "deformed", "static"),
    (("epsilon",), "linear", "static"),
    (("delta", "epsilon"), "deformed", "total"),
]


@pytest.mark.parametrize("start", ["rest", "periodic"])
@pytest.mark.parametrize("ends", [("pressure", "pressure", 0.0), ("flow", "windkessel", 50.0)])
@pytest.mark.parametrize("corrections, law, eps_boundary", CASES)
def test_one_vessel_network_is_the_single_vessels_corrected_run(start, ends, corrections, law, eps_boundary):
    kind_in, kind_out, visc = ends
    v, f = vessel(wall_viscosity_pa_s=visc), fluid()
    if kind_in == "pressure":
        wave = FourierPressure(1.0, 1000.0, (500.0,), (300.0,)) if start == "periodic" else quiet_start(2000.0)
        inlet = PressureEnd(wave, "inlet")
    else:
        inlet = FlowEnd(FourierPressure(1.0, 1e-4, (-1e-4,), ()), "inlet")
    outlet = (
        PressureEnd(FourierPressure(1.0, 0.0, (0.0,), (0.0,)), "outlet")
        if kind_out == "pressure"
        else WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    )
    # one period of the 1 Hz forcing (every phase of it; from rest the start-up with it): the
    # two ways of computing the same run differ by their arithmetic alone, at every step
    num = Numerics(1.0, 16, 10, 0.005, 0.005, 0.5, 0.5, start=start, radial_basis="spectral")
    opts = ModelOptions(corrections=corrections, pressure_law=law, epsilon_boundary=eps_boundary)
    one = Simulation(Problem(v, f, inlet, outlet), num, opts).run()
    net = NetworkProblem((Segment("tube", v, None, inlet=inlet, outlet=outlet),), f)
    res = NetworkSimulation(net, num, {"tube": 16}, opts).run()
    tube = res.vessels["tube"]
    # the two differ in their arithmetic (modes against nodal radial solves, a tree
    # elimination against a tridiagonal one): measured 1.8e-10 at worst from the periodic
    # start, 1.3e-11 from rest
    tol = 1e-9 if start == "periodic" else 1e-10
    for c, x in one.probes.items():
        assert np.abs(tube.probes[c] - x).max() <= tol * max(np.abs(x).max(), 1e-30), c
    for name in ("vz_mid_m_s", "eta_field_m", "pressure_field_pa", "vz_field_m_s", "eta_zt_m"):
        a, b = getattr(one, name), getattr(tube, name)
        assert np.abs(a - b).max() <= tol * np.abs(a).max(), name
    assert one.probes["eta01_mid_m" if "delta" in corrections else "eta10_mid_m"].any()
    # (4) the corrected total's verification, as the single vessel's
    assert abs(tube.verification["mass_balance"]) < 1e-13
    assert abs(res.verification["mass_balance"]) < 1e-13
    if kind_in == "flow":
        assert tube.verification["flow_end_residual"] < 1e-13
    for name in corrections:
        assert tube.regime["corrections"][name]["largest"] > 0


@pytest.mark.parametrize("corrections, law", [(("delta",), "deformed"), (("epsilon",), "linear")])
def test_a_vessel_split_at_a_junction_is_the_unsplit_vessel_with_corrections(corrections, law):
    v, f = vessel(wall_viscosity_pa_s=30.0), fluid()
    half = Vessel(**{**v.__dict__, "length_m": v.length_m / 2})
    inlet = PressureEnd(FourierPressure(1.0, 1000.0, (500.0,), (300.0,)), "inlet")
    outlet = WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    opts = ModelOptions(corrections=corrections, pressure_law=law)
    errors = []
    for nz in (16, 32) if "epsilon" in corrections else (16,):
        dt = 0.08 / nz
        num = Numerics(1.0, nz, 10, dt, dt, 0.25, 0.5, start="periodic", radial_basis="spectral")
        whole = NetworkSimulation(
            NetworkProblem((Segment("whole", v, None, inlet=inlet, outlet=outlet),), f), num, {"whole": nz}, opts
        ).run()
        split = NetworkProblem((Segment("a", half, None, inlet=inlet), Segment("b", half, "a", outlet=outlet)), f)
        parts = NetworkSimulation(split, num, {"a": nz // 2, "b": nz // 2}, opts).run()
        w, a, b = whole.vessels["whole"], parts.vessels["a"], parts.vessels["b"]
        joined = np.concatenate([a.eta_zt_m, b.eta_zt_m[:, 1:]], axis=1)
        p = np.concatenate([a.pressure_field_pa, b.pressure_field_pa[:, 1:]], axis=1)
        errors.append(
            max(
                np.abs(joined - w.eta_zt_m).max() / np.abs(w.eta_zt_m).max(),
                np.abs(p - w.pressure_field_pa).max() / np.abs(w.pressure_field_pa).max(),
                np.abs(b.probes["flow_outlet_m3_s"] - w.probes["flow_outlet_m3_s"]).max()
                / np.abs(w.probes["flow_outlet_m3_s"]).max(),
            )
        )
        # the correction is not negligible where it is compared
        part = "eta01_mid_m" if "delta" in corrections else "eta10_mid_m"
        assert np.abs(w.probes[part]).max() > 1e-4 * np.abs(w.probes["eta_mid_m"]).max()
    if "epsilon" in corrections:
        # measured 2.9e-8 and 3.6e-9: the one-sided ∂v/∂z at the junction's two cells
        assert errors[0] < 1e-7 and np.log2(errors[0] / errors[1]) > 2.5, errors
    else:
        assert errors[0] < 1e-14, errors


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_each_corrections_junction_conserves_flow_and_shares_its_pressure(wall_viscosity):
    problem = bifurcation(wall_viscosity)
    nz = 16
    num = Numerics(0.2, nz, 12, 0.005, 0.005, 0.2, 0.0, start="rest", radial_basis="spectral")
    opts = ModelOptions(corrections=("delta", "epsilon"), pressure_law="deformed")
    sim = NetworkSimulation(problem, num, {n: nz for n in problem.names}, opts)
    op, nb = sim.op, sim.op.num
    sim.advance(8)  # away from rest
    members = nb.groups[list(nb.group_pid).index(nb.pid[nb.node_start[1]])]
    eta_before = {n: sim.corr[n][0].copy() for n in sim.parts} | {"zeroth": sim.eta.copy()}
    reports: dict = {}
    kept: list = []
    sim.advance(24, record=lambda k, lv: kept.append(lv), reports=reports)
    cells = (nb.cell_start[1] - 1, nb.cell_start[1], nb.cell_start[2])
    for name in sim.parts:
        scale = max(abs(q[c]) for _, q, _ in reports[name] for c in cells)
        assert scale > 0
        for i, (p, q_mid, _) in enumerate(reports[name]):
            old = kept[i - 1] if i else {n: type("L", (), {"eta": e}) for n, e in eta_before.items()}
            eta, new = old[name].eta, kept[i][name].eta
            # pressure: one unknown for the members (the correction's p¹ is continuous)
            assert np.ptp(p[nb.pid[members]]) == 0.0
            # mass: the members' volume change is the parent's last cell's flow less the
            # daughters' first cells', plus the δ-correction's own source at the members
            stored = (op.W[members] * (new[members] - eta[members])).sum() / op.dt
            if name == "delta":
                e0, e1 = old["zeroth"].eta[members], kept[i]["zeroth"].eta[members]
                stored += (op.W[members] * (e1**2 - e0**2) / (2 * op.R_node[members] * op.dt)).sum()
            net = q_mid[cells[0]] - q_mid[cells[1]] - q_mid[cells[2]]
            assert abs(stored - net) < 1e-12 * scale, (name, i, stored, net)


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_the_periodic_start_is_the_orbit_of_the_corrected_scheme(wall_viscosity):
    problem = bifurcation(wall_viscosity)
    num = Numerics(2.0, 16, 12, 0.005, 0.005, 2.0, 0.0, start="periodic", radial_basis="spectral")
    opts = ModelOptions(corrections=("delta", "epsilon"), pressure_law="linear", epsilon_boundary="total")
    res = NetworkSimulation(problem, num, {n: 16 for n in problem.names}, opts).run()
    # measured 4.2e-10 (the zeroth order alone: 1.2e-10)
    assert res.periodicity["change"]["max"] < 2e-9
    assert res.verification["junction_mass_balance"] < 1e-13
    assert abs(res.verification["mass_balance"]) < 1e-12
    assert res.verification["flow_end_residual"] < 1e-13
    for v in res.vessels.values():
        assert set(v.regime["corrections"]) == {"delta", "epsilon"}
        assert v.regime["mass_balance"] is not None


def test_the_papers_epsilon_correction_is_refused_on_a_network():
    problem = bifurcation(0.0)
    num = Numerics(0.1, 8, 8, 0.01, 0.01, 0.1, 0.0, start="rest", radial_basis="spectral")
    with pytest.raises(ParameterError, match="epsilon-paper"):
        NetworkSimulation(problem, num, {n: 8 for n in problem.names}, ModelOptions(corrections=("epsilon-paper",)))


def test_a_periodic_start_too_large_for_memory_is_refused_with_its_size(monkeypatch):
    import pipeline.model.network_simulation as ns

    monkeypatch.setattr(ns, "MAX_PERIOD_BYTES", 1e5)
    problem = bifurcation(0.0)
    num = Numerics(2.0, 16, 12, 0.005, 0.005, 2.0, 0.0, start="periodic", radial_basis="spectral")
    with pytest.raises(ParameterError, match="GB"):
        NetworkSimulation(problem, num, {n: 16 for n in problem.names}, ModelOptions(corrections=("epsilon",)))


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_a_total_pressure_junction_holds_p_plus_half_rho_v2_continuous_at_order_epsilon(wall_viscosity):
    from pipeline.model.network_corrections import junction_dynamic_offsets

    base = bifurcation(wall_viscosity)
    problem = NetworkProblem(base.segments, base.fluid, "total-pressure")
    num = Numerics(2.0, 16, 12, 0.005, 0.005, 2.0, 0.0, start="periodic", radial_basis="spectral")
    opts = ModelOptions(corrections=("epsilon",), pressure_law="linear")
    sim = NetworkSimulation(problem, num, {n: 16 for n in problem.names}, opts)
    res = sim.run()
    nb = sim.op.num
    # p + ρ⟨v⁰⁰²⟩/2 of every member at the last level: one value (the static pressures differ)
    dyn = junction_dynamic_offsets(sim.op, sim.w[None])[0]
    a, i1, i2 = (res.vessels[n].probes for n in problem.names)
    ends = (
        (a["pressure_outlet_pa"][-1], nb.node_start[1] - 1),
        (i1["pressure_inlet_pa"][-1], nb.node_start[1]),
        (i2["pressure_inlet_pa"][-1], nb.node_start[2]),
    )
    total = [p + dyn[node] for p, node in ends]
    assert np.ptp(total) <= 1e-12 * abs(total[0])
    assert abs(ends[0][0] - ends[1][0]) > 1e3 * np.ptp(total)  # the static pressure jumps
    assert res.verification["junction_mass_balance"] < 1e-13
    assert res.periodicity["change"]["max"] < 1e-9


def test_a_total_pressure_junction_needs_the_epsilon_correction():
    base = bifurcation(0.0)
    problem = NetworkProblem(base.segments, base.fluid, "total-pressure")
    num = Numerics(0.1, 8, 8, 0.01, 0.01, 0.1, 0.0, start="rest", radial_basis="spectral")
    with pytest.raises(ParameterError, match="epsilon"):
        NetworkSimulation(problem, num, {n: 8 for n in problem.names}, ModelOptions(corrections=("delta",)))


def test_a_tapered_network_with_corrections_conserves_mass_to_round_off():
    """A tapered aorta into two iliacs, both corrections with the deformed wall law: every
    vessel's corrected total keeps its mass balance over the last cycle and the junction its
    flow to round-off (the sources at the nodes and cells of a taper are the local ones)."""
    base = bifurcation(20.0)
    aorta = base.segments[0]
    tapered = Segment(
        "aorta", aorta.vessel, None, outlet_radius_m=0.0075, outlet_wall_thickness_m=0.9e-3, inlet=aorta.inlet
    )
    problem = NetworkProblem((tapered,) + base.segments[1:], base.fluid)
    num = Numerics(2.0, 16, 12, 0.005, 0.005, 2.0, 0.0, start="periodic", radial_basis="spectral")
    opts = ModelOptions(corrections=("delta", "epsilon"), pressure_law="deformed")
    res = NetworkSimulation(problem, num, {n: 16 for n in problem.names}, opts).run()
    assert res.verification["junction_mass_balance"] < 1e-13
    for v in res.vessels.values():
        assert abs(v.verification["mass_balance"]) < 1e-11, v.verification
    assert res.verification["flow_end_residual"] < 1e-13
    assert np.abs(res.vessels["aorta"].probes["eta01_mid_m"]).max() > 0


def test_the_period_sweep_folds_a_load_into_what_its_transform_gave():
    """The load's part of the harmonic solve from its response (network_periodic's module
    docstring) is the transform's, Σ_i (q_row_i/2)(1 + z) l̂_i/(z − a_i) per harmonic and
    Σ_k w_k Re(l̂_k/(z_k − a)) at level 0, to round-off, for random loads added in chunks of
    three steps, N even and odd."""
    from pipeline.model.network_periodic import PeriodSweep

    problem = bifurcation(0.0)
    num = Numerics(1.0, 8, 8, 0.01, 0.01, 1.0, 0.0, start="rest", radial_basis="spectral")
    op = NetworkSimulation(problem, num, {n: 8 for n in problem.names}, ModelOptions(corrections=("epsilon",))).op
    rng = np.random.default_rng(3)
    for N in (20, 21):
        load = rng.standard_normal((N,) + op.a.shape)
        sweep = PeriodSweep(op, N)
        for n0 in range(0, N, 3):
            m = min(3, N - n0)
            sweep.add({"p_mid": np.zeros((m, 0)), "d": np.zeros((m, 1)), "load": load[n0 : n0 + m]}, np.zeros(0))
        data = sweep.data()
        k = np.arange(N // 2 + 1)
        z = np.exp(2j * np.pi * k / N)[:, None, None]
        l_hat = np.fft.fft(load, axis=0)[: k.size] / N
        lam = l_hat / (z - op.a[None])
        flow = np.einsum("ic,kic->kc", 0.5 * op.q_row, lam * (1.0 + z))
        folded = np.fft.rfft(data.load_flow, axis=0) / N + np.einsum(
            "ic,kic->kc", 0.5 * op.q_row * (1.0 + op.a) * data.load_end / N, z / (z - op.a[None])
        )
        assert np.abs(folded - flow).max() < 1e-12 * np.abs(flow).max()
        weight = np.where((k == 0) | (2 * k == N), 1.0, 2.0)
        level0 = np.einsum("k,kic->ic", weight, lam).real
        u0 = data.load_end / (1.0 - op.a**N)
        assert np.abs(u0 - level0).max() < 1e-12 * np.abs(level0).max()
        if N % 2 == 0:
            # the Nyquist harmonic alone, for where it is left out
            assert np.allclose(data.load_nyquist / (-1.0 - op.a), lam[-1].real, rtol=0, atol=1e-13 * np.abs(lam).max())


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_the_corrections_periodic_start_does_not_depend_on_its_chunks(monkeypatch, wall_viscosity):
    """The period swept one step at a time, in chunks of 7 and in one chunk gives the same
    periodic start of both corrections (and of the total-pressure junction's ε) to round-off."""
    base = bifurcation(wall_viscosity)
    # 50 steps a period: chunks of 7 leave a last chunk of 1 (as 200 steps left one of 4)
    num = Numerics(1.0, 16, 12, 0.02, 0.02, 1.0, 0.0, start="periodic", radial_basis="spectral")
    cases = [
        (base, ModelOptions(corrections=("delta", "epsilon"), pressure_law="deformed", epsilon_boundary="total")),
        (NetworkProblem(base.segments, base.fluid, "total-pressure"), ModelOptions(corrections=("epsilon",))),
    ]
    for problem, opts in cases:
        states = []
        unknowns = 11 * 48  # 11 free radial modes in each of 3 × 16 cells
        for steps in (1, 7, 10**6):
            monkeypatch.setattr(NetworkSimulation, "PERIOD_CHUNK_VALUES", steps * unknowns)
            sim = NetworkSimulation(problem, num, {n: 16 for n in problem.names}, opts)
            assert sim.op.a.size == unknowns
            states.append(sim.corr)
        for name in states[0]:
            for i in range(3):
                ref = states[-1][name][i]
                for other in states[:-1]:
                    assert np.abs(other[name][i] - ref).max() <= 1e-12 * np.abs(ref).max(), (name, i)
