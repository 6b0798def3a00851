"""The zeroth order on a network (pipeline.model.network*): the one-vessel network is the
single vessel, the exact periodic solution of a bifurcation (Womersley in every vessel, the
junction laws, Windkessels) at the observed order 2, mass conserved at the junction to
round-off, a vessel split at a junction of equal properties is the unsplit vessel, the
periodic start is the scheme's orbit, and a taper's steady pressure drop converges to its
exact integral. Every parameter set is synthetic (the bifurcation borrows benchmark 4's
sizes; no measurement is involved)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import fluid, quiet_start, vessel

from pipeline.model import (
    FlowEnd,
    Fluid,
    FourierPressure,
    ModelOptions,
    Numerics,
    ParameterError,
    PressureEnd,
    Problem,
    ResistanceEnd,
    Simulation,
    Vessel,
    WindkesselEnd,
)
from pipeline.model.exact import NetworkPeriodicSolution
from pipeline.model.network import NetworkProblem, Segment
from pipeline.model.network_operator import NetworkOperator
from pipeline.model.network_simulation import NetworkSimulation

P_REF = 9466.667


def bifurcation(wall_viscosity=0.0, flow=None) -> NetworkProblem:
    """An aorta splitting into two equal iliacs with Windkessels (benchmark 4's sizes)."""
    f = Fluid(1060.0, 4e-3)
    kw = dict(poisson_ratio=0.5, wall_viscosity_pa_s=wall_viscosity, reference_pressure_pa=P_REF, prestress_term=False)
    aorta = Vessel(0.0086, 0.086, 1.032e-3, 5e5, **kw)
    iliac = Vessel(0.006, 0.085, 0.72e-3, 7e5, **kw)
    q = flow or FourierPressure(1.0, 5e-5, (-3e-5, 1e-5), (2e-5, -0.5e-5))
    wk = WindkesselEnd(6.8123e7, 3.6664e-10, 3.1013e9, venous_pressure_pa=-P_REF)
    return NetworkProblem(
        (
            Segment("aorta", aorta, None, inlet=FlowEnd(q, "inlet")),
            Segment("iliac_1", iliac, "aorta", outlet=wk),
            Segment("iliac_2", iliac, "aorta", outlet=wk),
        ),
        f,
    )


def net_run(problem, nz, dt, duration=1.0, start="periodic", nr=12, basis="spectral"):
    num = Numerics(duration, nz, nr, dt, dt, duration, 0.0, start=start, radial_basis=basis)
    sim = NetworkSimulation(problem, num, {n: nz for n in problem.names})
    return sim.run(), sim


def one_vessel_ends(kind_in: str, kind_out: str):
    """The inlet and outlet conditions of the one-vessel comparisons (a pressure or flow inlet;
    a pressure, Windkessel, resistance or flow outlet)."""
    inlet = (
        PressureEnd(quiet_start(2000.0), "inlet")
        if kind_in == "pressure"
        else FlowEnd(FourierPressure(1.0, 1e-4, (-1e-4,), ()), "inlet")
    )
    outlet = {
        "pressure": PressureEnd(FourierPressure(1.0, 0.0, (0.0,), (0.0,)), "outlet"),
        "windkessel": WindkesselEnd(1e7, 1e-9, 1e8, side="outlet"),
        "resistance": ResistanceEnd(1e7),
        "flow": FlowEnd(FourierPressure(1.0, 1e-5, (-1e-5,), ()), "outlet"),
    }[kind_out]
    return inlet, outlet


@pytest.mark.parametrize("start", ["rest", "periodic"])
@pytest.mark.parametrize(
    "ends",
    [
        ("pressure", "pressure", 0.0),
        ("flow", "windkessel", 50.0),
        ("pressure", "resistance", 0.0),
    ],
)
def test_one_vessel_network_is_the_single_vessel(start, ends):
    kind_in, kind_out, visc = ends
    v, f = vessel(wall_viscosity_pa_s=visc), fluid()
    inlet, outlet = one_vessel_ends(kind_in, kind_out)
    num = Numerics(2.0, 16, 10, 0.005, 0.005, 0.5, 1.0, start=start, radial_basis="spectral")
    one = Simulation(Problem(v, f, inlet, outlet), num, ModelOptions(corrections=(), pressure_law="linear")).run()
    net = NetworkProblem((Segment("tube", v, None, inlet=inlet, outlet=outlet),), f)
    res = NetworkSimulation(net, num, {"tube": 16}).run().vessels["tube"]
    for c, x in one.probes.items():
        assert np.abs(res.probes[c] - x).max() <= 1e-10 * max(np.abs(x).max(), 1e-30), c
    for name in ("vz_mid_m_s", "eta_field_m", "pressure_field_pa", "vz_field_m_s"):
        a, b = getattr(one, name), getattr(res, name)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), name
    for name in ("vr_mid_m_s", "vr_field_m_s"):  # a difference quotient of the velocities
        a, b = getattr(one, name), getattr(res, name)
        assert np.abs(a - b).max() <= 1e-8 * np.abs(a).max(), name
    assert np.array_equal(res.probes["eta_inlet_m"], res.eta_zt_m[:, 0])


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_bifurcation_converges_to_the_exact_periodic_solution_at_order_two(wall_viscosity):
    problem = bifurcation(wall_viscosity)
    exact = NetworkPeriodicSolution(problem)
    errors = []
    for nz, dt in ((8, 0.01), (16, 0.005), (32, 0.0025)):
        res, _ = net_run(problem, nz, dt)
        worst = 0.0
        for seg in problem.segments:
            v = res.vessels[seg.name]
            for z, suffix in ((seg.vessel.length_m / 2, "mid"), (seg.vessel.length_m, "outlet"), (0.0, "inlet")):
                e = exact.at(seg.name, z, v.time_s)
                for key, col in (("pressure_pa", "pressure"), ("flow_m3_s", "flow")):
                    worst = max(
                        worst,
                        np.abs(v.probes[f"{col}_{suffix}_{'pa' if col == 'pressure' else 'm3_s'}"] - e[key]).max()
                        / np.abs(e[key]).max(),
                    )
            e = exact.at(seg.name, seg.vessel.length_m / 2, v.time_s)
            worst = max(worst, np.abs(v.probes["eta_mid_m"] - e["eta_m"]).max() / np.abs(e["eta_m"]).max())
        errors.append(worst)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[0] < 1e-3
    assert np.all(np.abs(orders - 2.0) < 0.1), (errors, orders)


def test_mass_is_conserved_at_the_junction_to_round_off():
    problem = bifurcation(20.0)
    res, sim = net_run(problem, 16, 0.005, duration=0.5, start="rest")
    a, i1, i2 = (res.vessels[n].probes for n in problem.names)
    scale = np.abs(a["flow_outlet_m3_s"]).max()
    assert np.abs(a["flow_outlet_m3_s"] - i1["flow_inlet_m3_s"] - i2["flow_inlet_m3_s"]).max() < 1e-12 * scale
    assert res.verification["junction_mass_balance"] < 1e-12 and res.verification["worst_junction"] == "aorta"
    eta = steps_conserve_the_junction(sim, 40, scale)
    assert np.allclose(eta, sim.eta, rtol=0, atol=1e-15 * np.abs(eta).max())


def steps_conserve_the_junction(sim, n_steps: int, scale: float) -> np.ndarray:
    """Step a bifurcation (vessels 0, 1, 2) ``n_steps`` steps, checking at every step that the
    junction's volume change is the parent's last cell's mid-step flow less the daughters'
    first cells' to round-off of ``scale``; the displacement the steps' pressures give."""
    op, num = sim.op, sim.op.num
    members = num.groups[list(num.group_pid).index(num.pid[num.node_start[1]])]
    report: list = []
    eta = sim.eta.copy()
    sim.advance(n_steps, report=report)
    for p, q_mid, _ in report:
        new = eta + (p[num.pid] - op.C * eta) / op.gamma
        stored = (op.W[members] * (new[members] - eta[members])).sum() / op.dt
        net = q_mid[num.cell_start[1] - 1] - q_mid[num.cell_start[1]] - q_mid[num.cell_start[2]]
        assert abs(stored - net) < 1e-12 * scale
        eta = new
    return eta


def test_a_vessel_split_at_a_junction_is_the_unsplit_vessel():
    v, f = vessel(wall_viscosity_pa_s=30.0), fluid()
    half = Vessel(**{**v.__dict__, "length_m": v.length_m / 2})
    inlet = PressureEnd(quiet_start(2000.0), "inlet")
    outlet = WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    num = Numerics(1.0, 16, 10, 0.005, 0.005, 0.25, 0.5, start="periodic", radial_basis="spectral")
    whole = NetworkSimulation(
        NetworkProblem((Segment("whole", v, None, inlet=inlet, outlet=outlet),), f), num, {"whole": 16}
    ).run()
    split = NetworkProblem((Segment("a", half, None, inlet=inlet), Segment("b", half, "a", outlet=outlet)), f)
    parts = NetworkSimulation(split, num, {"a": 8, "b": 8}).run()
    w, a, b = whole.vessels["whole"], parts.vessels["a"], parts.vessels["b"]
    joined = np.concatenate([a.eta_zt_m, b.eta_zt_m[:, 1:]], axis=1)
    assert np.abs(joined - w.eta_zt_m).max() < 1e-11 * np.abs(w.eta_zt_m).max()
    assert np.array_equal(a.eta_zt_m[:, -1], a.probes["eta_outlet_m"])
    p = np.concatenate([a.pressure_field_pa, b.pressure_field_pa[:, 1:]], axis=1)
    assert np.abs(p - w.pressure_field_pa).max() < 1e-10 * np.abs(w.pressure_field_pa).max()
    assert (
        np.abs(a.probes["pressure_outlet_pa"] - w.probes["pressure_mid_pa"]).max()
        < 1e-10 * np.abs(w.probes["pressure_mid_pa"]).max()
    )
    q = w.probes["flow_mid_m3_s"]
    assert np.abs(a.probes["flow_outlet_m3_s"] - b.probes["flow_inlet_m3_s"]).max() < 1e-13 * np.abs(q).max()
    for key in ("flow_inlet_m3_s", "pressure_inlet_pa"):
        assert np.abs(a.probes[key] - w.probes[key]).max() < 1e-10 * np.abs(w.probes[key]).max()
    for key in ("flow_outlet_m3_s", "pressure_outlet_pa", "windkessel_pressure_pa"):
        assert np.abs(b.probes[key] - w.probes[key]).max() < 1e-10 * np.abs(w.probes[key]).max()


@pytest.mark.parametrize("wall_viscosity", [0.0, 20.0])
def test_periodic_start_is_the_orbit_of_the_scheme(wall_viscosity):
    res, _ = net_run(bifurcation(wall_viscosity), 16, 0.005, duration=2.0)
    assert res.periodicity["change"]["max"] < 1e-9


def _taper(Q: float, R_out: float) -> NetworkProblem:
    """One vessel tapering linearly from 6 to 3 mm over 0.2 m, a steady inflow Q [m³/s] into a
    resistance R_out [Pa s/m³]."""
    v = Vessel(0.006, 0.2, 0.6e-3, 4e5, reference_pressure_pa=P_REF, prestress_term=False)
    seg = Segment(
        "taper",
        v,
        None,
        outlet_radius_m=0.003,
        outlet_wall_thickness_m=0.3e-3,
        inlet=FlowEnd(FourierPressure(1.0, Q, (0.0,), ()), "inlet"),
        outlet=ResistanceEnd(R_out),
    )
    return NetworkProblem((seg,), Fluid(1060.0, 4e-3))


def test_a_tapered_vessel_has_the_exact_steady_pressure_drop_at_order_two():
    """Steady flow Q through a linear taper into a resistance: p(0) = R_out Q + ∫ 8μQ/(πr⁴) dz
    (Poiseuille in every section)."""
    Q, R_out, r0, r1 = 5e-6, 1e8, 0.006, 0.003
    problem = _taper(Q, R_out)
    f, v = problem.fluid, problem.segments[0].vessel
    # ∫₀ᴸ dz/r(z)⁴ for r linear: L (1/r0³ − 1/r1³)/(3 (r1 − r0))
    exact = R_out * Q + 8 * f.viscosity_pa_s * Q / math.pi * v.length_m * (1 / r0**3 - 1 / r1**3) / (3 * (r1 - r0))
    errors = []
    for nz in (8, 16, 32):
        num = Numerics(0.1, nz, 9, 0.05, 0.05, 0.1, 0.0, start="periodic", radial_basis="spectral")
        res = NetworkSimulation(problem, num, {"taper": nz}).run().vessels["taper"]
        assert np.allclose(res.probes["flow_outlet_m3_s"], Q, rtol=1e-10)
        errors.append(abs(res.probes["pressure_inlet_pa"][0] - exact) / (exact - R_out * Q))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3 and np.all(orders > 1.9), (errors, orders)


def test_a_tapered_vessel_has_the_exact_steady_radial_velocity():
    """Steady Poiseuille flow Q in a linear taper, v_z = 2Q/(πR²) (1 − s²) with s = r/R(z):
    continuity at fixed r gives v_r = 2QR'/(πR²) s (1 − s²), regular on the axis (the taper's
    share of ∂v_z/∂z at fixed s is not left over as 1/r), at order two in the axial cells."""
    Q, r0, r1 = 5e-6, 0.006, 0.003
    problem = _taper(Q, 1e8)
    v = problem.segments[0].vessel
    errors = []
    for nz in (8, 16, 32):
        num = Numerics(0.1, nz, 9, 0.05, 0.05, 0.1, 0.0, start="periodic", radial_basis="spectral")
        res = NetworkSimulation(problem, num, {"taper": nz}).run().vessels["taper"]
        R = res.r_m[-1]
        s = res.r_m / R
        exact = 2 * Q * (r1 - r0) / v.length_m / (math.pi * R**2) * s * (1 - s**2)
        errors.append(float(np.abs(res.vr_mid_m_s - exact).max() / np.abs(exact).max()))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3 and np.all(orders > 1.9), (errors, orders)


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda s: [s[0], Segment("iliac_1", s[1].vessel, "nowhere", outlet=s[1].outlet), s[2]], "parent"),
        (lambda s: [s[0], s[1], Segment("iliac_1", s[2].vessel, "aorta", outlet=s[2].outlet)], "name"),
        (lambda s: [s[0], Segment("iliac_1", s[1].vessel, None, outlet=s[1].outlet, inlet=s[0].inlet), s[2]], "root"),
        (lambda s: [Segment("aorta", s[0].vessel, "iliac_1", inlet=s[0].inlet), s[1], s[2]], "root"),
        (lambda s: [s[0], Segment("iliac_1", s[1].vessel, "aorta"), s[2]], "outlet"),
        (lambda s: [Segment("aorta", s[0].vessel, None, inlet=s[0].inlet, outlet=s[1].outlet), s[1], s[2]], "outlet"),
        (
            lambda s: [s[0], Segment("iliac_1", s[1].vessel, "aorta", inlet=s[0].inlet, outlet=s[1].outlet), s[2]],
            "inlet",
        ),
    ],
)
def test_bad_topologies_are_refused_naming_the_vessel(change, words):
    good = bifurcation()
    with pytest.raises(ParameterError) as err:
        NetworkProblem(tuple(change(list(good.segments))), good.fluid)
    assert words in str(err.value)


def test_a_cycle_of_parents_is_refused():
    good = bifurcation()
    s = list(good.segments)
    loop = [
        s[0],
        Segment("x", s[1].vessel, "y", outlet=s[1].outlet),
        Segment("y", s[1].vessel, "x", outlet=s[1].outlet),
        s[1],
        s[2],
    ]
    with pytest.raises(ParameterError, match="cycle"):
        NetworkProblem(tuple(loop), good.fluid)


def test_a_taper_to_a_non_positive_radius_is_refused():
    with pytest.raises(ParameterError, match="outlet_radius_m"):
        Segment("t", vessel(), None, outlet_radius_m=-0.001)


def test_a_segment_of_a_network_may_be_shorter_than_its_radius():
    """ADAN56 cuts its aortic arch into segments shorter than their radius; a single vessel
    keeps the slender-tube bound."""
    from pipeline.model.parameters import SegmentVessel

    short = SegmentVessel(0.013, 0.0096, 1.5e-3, 4e5)
    assert short.length_m < short.radius_m
    with pytest.raises(ParameterError, match="length_m"):
        Vessel(0.013, 0.0096, 1.5e-3, 4e5)
    with pytest.raises(ParameterError, match="length_m"):
        SegmentVessel(0.013, 0.0, 1.5e-3, 4e5)


@pytest.mark.parametrize("args", [{"column": "pressure_mid_pa", "vessel": "iliac_1"}, {"column": "pressure_mid_pa"}])
def test_a_gauge_reference_is_put_on_a_networks_datum(args):
    """A gauge pressure compared with a network's simulated pressure (relative to the network's
    reference_pressure_pa, which every vessel shares) loses that reference pressure, whether the
    metric reads one vessel's site or the network as a whole."""
    from types import SimpleNamespace as NS

    from pipeline.experiments import MetricSpec
    from pipeline.extract import Context
    from pipeline.validation import _on_value_datum

    res, _ = net_run(bifurcation(), 8, 0.01, duration=1.0)
    m = MetricSpec("p_max", "", "probe_max", "zeroth", "relative_error", None, 0.1, "-", args, False)
    ref = {"kind": "measured", "unit": "Pa", "value": 16000.0, "datum": "gauge", "source": "a test value"}
    ctx = Context({"zeroth": res})
    out = _on_value_datum(NS(path="experiment.toml"), m, ref, ctx)
    assert out["datum"] == "reference" and out["value"] == pytest.approx(16000.0 - P_REF, rel=1e-12)
    assert out["as_given_pa"] == 16000.0 and "reference_pressure_pa" in ctx.notes[0]


def test_the_periodic_solve_skips_only_the_harmonics_no_datum_forces(monkeypatch):
    """A Fourier inflow of two harmonics forces 3 of the 101 harmonics of a 200-step period
    (the others are the DFT's round-off): the state from those alone is the state from all
    of them to round-off."""
    from pipeline.model import network_periodic as npd

    problem = bifurcation(wall_viscosity=20.0)
    num = Numerics(1.0, 16, 12, 0.005, 0.005, 1.0, 0.0, start="rest", radial_basis="spectral")
    sim = NetworkSimulation(problem, num, {n: 16 for n in problem.names})
    solved = []
    harmonic_systems = sim.op.harmonic_systems

    def counted(z):
        solved.append(len(z))
        return harmonic_systems(z)

    monkeypatch.setattr(sim.op, "harmonic_systems", counted)
    few = npd.periodic_network_state(sim.op, 200)
    assert sum(solved) == 3
    monkeypatch.setattr(npd, "ROUND_OFF", -1.0)  # every harmonic
    every = npd.periodic_network_state(sim.op, 200)
    assert sum(solved) == 3 + 100  # all but the Nyquist harmonic
    for a, b in zip(few, every, strict=True):
        assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()


@pytest.mark.parametrize("start", ["rest", "periodic"])
def test_a_few_ends_in_python_floats_step_as_the_arrays(monkeypatch, start):
    """The step takes up to FEW_ENDS flux ends in Python floats: the same bits as the arrays
    (the bifurcation's three ends, a flow inlet and two Windkessels; P, Q and the ends' flows
    of every step and the levels)."""
    from pipeline.model import network_operator

    def stepped(few: int):
        monkeypatch.setattr(network_operator, "FEW_ENDS", few)
        problem = bifurcation(20.0)
        num = Numerics(0.2, 8, 9, 0.005, 0.005, 0.2, 0.0, start=start, radial_basis="spectral")
        sim = NetworkSimulation(problem, num, {n: 8 for n in problem.names})
        report: list = []
        sim.advance(40, report=report)
        assert (sim.op._kept.few is not None) == (few > 0)
        return [a for step in report for a in step] + [sim.eta, sim.w, sim.x]

    for a, b in zip(stepped(4), stepped(0), strict=True):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()


@pytest.mark.parametrize("seed", range(3))
def test_signed_sums_are_the_sparse_products_to_the_last_bit(seed):
    """linalg.SignedSums (the step's right-hand side) against SciPy's CSR product of the same
    ±1 matrix, bit for bit: rows of 0 to 6 entries in any stored order, x with signed zeros,
    opposite values and magnitudes over 30 decades; and the network's own map on a bifurcation."""
    import scipy.sparse as sp

    from pipeline.model.linalg import SignedSums

    rng = np.random.default_rng(seed)
    n_rows, n_cols = 40, 70
    rows, cols = [], []
    for r in range(n_rows):
        c = rng.choice(n_cols, size=int(rng.integers(0, 7)), replace=False)
        rows += [r] * c.size
        cols += list(c)
    perm = rng.permutation(len(rows))  # a stored order that is not sorted
    data = rng.choice([-1.0, 1.0], size=len(rows))
    A = sp.csr_matrix((n_rows, n_cols))
    A.indptr = np.searchsorted(np.sort(rows), np.arange(n_rows + 1)).astype(np.int32)
    order = np.argsort(np.array(rows)[perm], kind="stable")
    A.indices, A.data = np.array(cols)[perm][order].astype(np.int32), data[perm][order]
    sums = SignedSums(A.indptr, A.indices, A.data, n_cols)
    for _ in range(20):
        x = rng.normal(size=n_cols) * 10.0 ** rng.uniform(-15, 15, size=n_cols)
        x[rng.random(n_cols) < 0.2] = -0.0
        x[:10] = -x[10:20]
        sums.x[:] = x
        got, want = sums.apply_kept(), A @ x
        assert got.tobytes() == want.tobytes()
    # every row one entry (no slot pads a row with 0.0): a sum of one −0.0 is +0.0
    one = sp.csr_matrix((rng.choice([-1.0, 1.0], size=n_cols), (rng.permutation(n_cols), np.arange(n_cols))))
    sums = SignedSums(one.indptr, one.indices, one.data, n_cols)
    sums.x[:] = np.where(rng.random(n_cols) < 0.5, -0.0, 1.0)
    assert sums.apply_kept().tobytes() == (one @ sums.x).tobytes()
    assert sums.apply(sums.x).tobytes() == (one @ sums.x).tobytes()
    op = NetworkOperator(bifurcation(), {"aorta": 8, "iliac_1": 6, "iliac_2": 6}, 9, "spectral", 0.001)
    x = rng.normal(size=op._rhs_op.shape[1])
    op._rhs_sums.x[:] = x
    assert op._rhs_sums.apply_kept().tobytes() == (op._rhs_op @ x).tobytes()
    assert op._rhs_sums.apply(x).tobytes() == (op._rhs_op @ x).tobytes()
    # many columns at once, complex (the harmonic systems' diagonal), built from its entries
    r_, c_, v_ = sp.find(A)
    built = SignedSums.of(r_, c_, v_, n_rows, n_cols)
    X = rng.normal(size=(n_cols, 5)) + 1j * rng.normal(size=(n_cols, 5))
    X[rng.random((n_cols, 5)) < 0.2] = -0.0
    canonical = A.copy()
    canonical.sort_indices()
    assert built.apply(X).tobytes() == (canonical @ X).tobytes()


@pytest.mark.parametrize("seed", range(3))
def test_the_tree_elimination_is_the_dense_solve(seed):
    """linalg.TreeSolver on a random tree (chains and junctions of up to four daughters), many
    complex systems at once, against numpy's dense solve of each."""
    from pipeline.model.linalg import TreeSolver

    rng = np.random.default_rng(seed)
    n = 60
    parent = np.full(n, -1)
    for i in range(1, n):
        parent[i] = i - 1 if rng.random() < 0.6 else int(rng.integers(0, i))
    K = 5
    off = rng.normal(size=(K, n)) + 1j * rng.normal(size=(K, n))
    diag = 8.0 + rng.normal(size=(K, n)) + 1j * rng.normal(size=(K, n))
    rhs = rng.normal(size=(K, n)) + 1j * rng.normal(size=(K, n))
    x = TreeSolver(parent).solve(diag, off, rhs)
    for k in range(K):
        A = np.diag(diag[k])
        for i in range(1, n):
            A[i, parent[i]] = A[parent[i], i] = off[k, i]
        assert np.abs(x[k] - np.linalg.solve(A, rhs[k])).max() <= 1e-12 * np.abs(x[k]).max()
