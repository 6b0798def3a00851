"""The semi-discrete periodic solution of a network (``periodic_solution = "semi-discrete"``,
pipeline/model/network_orbit.py): the Crank–Nicolson run from the periodic start converges
to it at the time scheme's order, its harmonics do not depend on the step the operator was
built with (the bilinear map is exact), the harmonics kept meet their stated tail, and its
levels conserve mass at the junctions."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from test_bad_input import NETWORK
from test_network import bifurcation

from pipeline import cli
from pipeline.config import ConfigError, load_any_config
from pipeline.model import Fluid, FourierPressure, Numerics, PressureEnd, ResistanceEnd, Vessel
from pipeline.model.errors import ParameterError
from pipeline.model.network import NetworkProblem, Segment
from pipeline.model.network_operator import NetworkOperator
from pipeline.model.network_orbit import NetworkOrbit, kept_harmonics
from pipeline.model.network_simulation import NetworkSimulation

COLUMNS = ("pressure_mid_pa", "flow_mid_m3_s", "eta_mid_m", "vz_axis_mid_m_s", "flow_outlet_m3_s")
FIELDS = ("eta_field_m", "pressure_field_pa", "vz_field_m_s")
PAIRS = (("pressure_mid_pa", "pressure_pa"), ("flow_mid_m3_s", "flow_m3_s"), ("eta_mid_m", "eta_m"))


def _run(problem, dt, solution, nz=16, duration=2.0):
    """A run from the periodic state of ``duration`` [s] (1 Hz forcing), its fields over the last cycle."""
    num = Numerics(duration, nz, 10, dt, 0.01, 0.25, duration - 1.0, start="periodic", radial_basis="spectral")
    sim = NetworkSimulation(problem, num, {n: nz for n in problem.names}, periodic_solution=solution)
    return sim.run()


def _difference(a, b) -> float:
    worst = 0.0
    for name, va in a.vessels.items():
        vb = b.vessels[name]
        for c in COLUMNS:
            worst = max(worst, float(np.abs(va.probes[c] - vb.probes[c]).max() / np.ptp(vb.probes[c])))
        for f in FIELDS:
            x, y = getattr(va, f), getattr(vb, f)
            worst = max(worst, float(np.abs(x - y).max() / np.ptp(y)))
    return worst


def _pressure_driven_taper(wall_viscosity: float) -> NetworkProblem:
    """A tapered parent between given pressures at its inlet and (through a resistance) its two
    daughters' outlets: the Dirichlet and resistance ends, and a taper."""
    kw = dict(poisson_ratio=0.5, wall_viscosity_pa_s=wall_viscosity, reference_pressure_pa=1e4, prestress_term=False)
    parent = Vessel(0.008, 0.1, 0.8e-3, 4e5, **kw)  # type: ignore[arg-type]
    kid = Vessel(0.005, 0.08, 0.5e-3, 6e5, **kw)  # type: ignore[arg-type]
    p_in = PressureEnd(FourierPressure(1.0, 1000.0, (-600.0, 150.0), (300.0,)), "inlet")
    return NetworkProblem(
        (
            Segment("parent", parent, None, outlet_radius_m=0.006, outlet_wall_thickness_m=0.6e-3, inlet=p_in),
            Segment("a", kid, "parent", outlet=ResistanceEnd(4e8)),
            Segment("b", kid, "parent", outlet=PressureEnd(FourierPressure(1.0, 0.0, (100.0,), ()), "outlet")),
        ),
        Fluid(1060.0, 4e-3),
    )


@pytest.mark.parametrize(
    "problem",
    [bifurcation(0.0), bifurcation(20.0), _pressure_driven_taper(0.0), _pressure_driven_taper(20.0)],
    ids=["windkessels-elastic", "windkessels-viscoelastic", "pressures-taper-elastic", "pressures-taper-viscoelastic"],
)
def test_the_stepped_run_converges_to_the_semi_discrete_solution_at_order_two(problem):
    # one cycle: both start on the periodic state, so every cycle of the stepped run differs from
    # the semi-discrete one by the same time error (two cycles' errors, measured: the same to 4e-6)
    exact = _run(problem, 0.01, "semi-discrete", duration=1.0)
    assert exact.steps == 0 and exact.periodicity["solution"] == "semi-discrete"
    errors = [_difference(_run(problem, dt, "stepped", duration=1.0), exact) for dt in (0.01, 0.005, 0.0025)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3
    assert np.all(np.abs(orders - 2.0) < 0.1), (errors, orders)


def test_the_harmonics_do_not_depend_on_the_operators_step():
    problem = bifurcation(20.0)
    cells = {n: 16 for n in problem.names}
    a, b = (NetworkOrbit(NetworkOperator(problem, cells, 10, "spectral", dt), 1.0) for dt in (0.01, 0.0007))
    assert a.K == b.K == 2  # the inflow's two harmonics
    for name in ("eta", "q", "x"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max() <= 1e-9 * np.abs(y).max(), name
    # the modal velocities (the mid-step gradient is Δt's own, (1 + z)/2 of the level's)
    cells_ = np.arange(0, 48, 5)
    assert np.abs(a.modes(cells_) - b.modes(cells_)).max() <= 1e-9 * np.abs(b.modes(cells_)).max()


def test_the_kept_harmonics_meet_their_tail():
    k = np.arange(200)
    c = np.zeros((200, 2), dtype=complex)
    c[1:, 0] = 0.5 * k[1:] ** -3.0  # amplitudes 2|c_k| = k^-3: the tail beyond K is Σ_{k>K} k^-3
    c[0, 1], c[3, 1] = 1.0, 0.25  # a mean and one harmonic: K = 3 for this column alone
    K = kept_harmonics([c], tail=1e-4)
    amp = k[1:] ** -3.0
    rest = np.array([amp[j:].sum() for j in range(amp.size)])  # rest[K] = Σ_{k > K}
    assert rest[K] <= 1e-4 < rest[K - 1]
    assert kept_harmonics([c[:, 1:]], tail=1e-4) == 3
    assert kept_harmonics([np.zeros((5, 1), dtype=complex)]) == 0


def test_values_on_a_grid_are_the_sums():
    problem = bifurcation()
    orbit = NetworkOrbit(NetworkOperator(problem, {n: 8 for n in problem.names}, 9, "spectral", 0.01), 1.0)
    t = np.arange(7) * 0.05 + 0.5  # 20 per period: the inverse FFT
    by_fft = orbit.at(orbit.eta, t)
    by_sums = orbit.at(orbit.eta, t[::-1])[::-1]  # not a grid: the sums
    assert np.abs(by_fft - by_sums).max() <= 1e-12 * np.abs(by_sums).max()
    uneven = np.array([0.0, 0.03, 0.06, 0.33])  # no grid of their own (1/0.03 is not whole): the step's
    assert orbit._grid(uneven) is None and orbit._grid(uneven, 0.01) is not None
    on_steps = orbit.at(orbit.q, uneven, 0.01)
    assert np.abs(on_steps - orbit.at(orbit.q, uneven)).max() <= 1e-12 * np.abs(on_steps).max()
    w = orbit.modes_at(t[:2], [3, 4])
    assert np.abs(w - orbit.at(orbit.modes([3, 4]), t[:2])).max() <= 1e-12 * np.abs(w).max()
    # more harmonics than the grid has points per period (K = 40 on 20 points, and on 8): the
    # harmonics above half the grid alias onto the lower ones at the grid's points, exactly
    orbit.K, orbit.omega = 40, 2.0 * np.pi * np.arange(41) / orbit.T
    hat = np.random.default_rng(3).standard_normal((41, 3, 2)) @ np.array([1.0, 1j])
    for times in (t, np.arange(11) * 0.125):
        assert orbit._grid(times) is not None
        by_sums = orbit.at(hat, times[::-1])[::-1]
        assert np.abs(orbit.at(hat, times) - by_sums).max() <= 1e-12 * np.abs(by_sums).max()


def test_the_semi_discrete_levels_conserve_mass():
    res = _run(bifurcation(20.0), 0.01, "semi-discrete")
    assert res.verification["junction_mass_balance"] < 1e-12
    assert abs(res.verification["mass_balance"]) < 1e-9
    assert res.periodicity["change"]["max"] < 1e-12  # periodic by construction (a consistency check)


def test_the_semi_discrete_solution_is_the_zeroth_orders_started_periodic():
    problem = bifurcation()
    cells = {n: 16 for n in problem.names}
    num = Numerics(1.0, 16, 10, 0.01, 0.01, 0.25, 0.0, start="rest", radial_basis="spectral")
    with pytest.raises(ParameterError, match="periodic_solution"):
        NetworkSimulation(problem, num, cells, periodic_solution="semi-discrete")
    with pytest.raises(ParameterError, match="periodic_solution"):
        NetworkSimulation(problem, num, cells, periodic_solution="exact")
    # a forcing without a period (a table that is not periodic) has no periodic solution
    from pipeline.model import FlowEnd, TablePressure

    root = problem.segments[0]
    table = FlowEnd(TablePressure([0.0, 2.0], [1e-5, 2e-5], periodic=False), "inlet")
    once = NetworkProblem((replace(root, inlet=table),) + problem.segments[1:], problem.fluid)
    with pytest.raises(ParameterError, match="periodic forcing"):
        NetworkSimulation(once, replace(num, start="periodic"), cells, periodic_solution="semi-discrete")


def test_a_configuration_asks_for_it_in_numerics(tmp_path):
    path = tmp_path / "net.toml"
    path.write_text(NETWORK.replace("[numerics]\n", '[numerics]\nperiodic_solution = "semi-discrete"\n', 1))
    cfg = load_any_config(path)
    assert cfg.periodic_solution == "semi-discrete"  # type: ignore[union-attr]
    out = tmp_path / "out"
    assert cli.main(["simulate", str(path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["periodicity"]["solution"] == "semi-discrete" and summary["periodicity"]["harmonics"] == 1
    assert 'periodic_solution = "semi-discrete"' in (out / "config.resolved.toml").read_text()
    for bad, words in (('"exact"', "one of"), ('"semi-discrete"\nstart = "rest"', "start")):
        path.write_text(NETWORK.replace("[numerics]\n", f"[numerics]\nperiodic_solution = {bad}\n", 1))
        with pytest.raises(ConfigError, match=words):
            load_any_config(path)


def test_it_is_the_default_of_the_zeroth_order_started_periodic_only(tmp_path):
    """The zeroth order started periodic takes the semi-discrete solution unless the
    configuration says "stepped"; corrections, a start from rest and the free boundary step."""
    path = tmp_path / "net.toml"
    cases = (
        ("", "semi-discrete"),
        ('periodic_solution = "stepped"\n', "stepped"),
        ('start = "rest"\n', "stepped"),
    )
    for numerics, solution in cases:
        path.write_text(NETWORK.replace("[numerics]\n", "[numerics]\n" + numerics, 1))
        assert load_any_config(path).periodic_solution == solution, numerics  # type: ignore[union-attr]
    path.write_text(NETWORK.replace("corrections = []", 'corrections = ["epsilon"]'))
    assert load_any_config(path).periodic_solution == "stepped"  # type: ignore[union-attr]
    free = 'corrections = []\nformulation = "free-boundary"'
    path.write_text(
        NETWORK.replace("corrections = []", free).replace("[numerics]\n", "[numerics]\nperiodic_tolerance = 1e-8\n")
    )
    assert load_any_config(path).periodic_solution == "stepped"  # type: ignore[union-attr]


def test_the_semi_discrete_solution_has_only_the_grids_error():
    """Against the exact periodic solution of the bifurcation (Womersley in every vessel, the
    junction laws, the Windkessels), at one coarse time step (10 ms, the stepped run's own
    error there is O(Δt²)): the semi-discrete solution converges at the axial grid's order 2,
    its time error being none."""
    from pipeline.model.exact import NetworkPeriodicSolution

    problem = bifurcation(20.0)
    exact = NetworkPeriodicSolution(problem)
    errors = []
    for nz in (8, 16, 32):
        res = _run(problem, 0.01, "semi-discrete", nz=nz)
        worst = 0.0
        for seg in problem.segments:
            v = res.vessels[seg.name]
            e = exact.at(seg.name, seg.vessel.length_m / 2, v.time_s)
            for col, key in PAIRS:
                worst = max(worst, float(np.abs(v.probes[col] - e[key]).max() / np.abs(e[key]).max()))
        errors.append(worst)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), (errors, orders)


def test_the_modal_sums_are_the_crank_nicolson_forms_without_their_cancellation():
    """σ and the modal harmonics in the semi-discrete form (no z) equal the Crank–Nicolson heat
    step's harmonic at the bilinear image z of each ω (exact algebra); in extended precision the
    new form is the more accurate at the mean (z − a of a slow mode is a small difference there)."""
    from pipeline.model.network_orbit import modal_rates, modal_sums

    problem = bifurcation(20.0)
    op = NetworkOperator(problem, {n: 16 for n in problem.names}, 10, "spectral", 0.01)
    orbit = NetworkOrbit(op, 1.0)
    sigma = modal_sums(op, modal_rates(op), op.rho * orbit.omega)
    by_z = op.harmonic_systems(orbit.z)[4]
    assert np.abs(sigma - by_z).max() <= 1e-12 * np.abs(sigma).max()
    cells = np.arange(0, 48, 5)
    w_z = -op.b[:, cells][None] * orbit.grad[:, None, cells] / (orbit.z[:, None, None] - op.a[:, cells][None])
    assert np.abs(orbit.modes(cells) - w_z).max() <= 1e-12 * np.abs(w_z).max()
    # the semi-discrete law itself: (ν + iρω) ŵ = −m̂ Ĝ at the level
    w = orbit.modes(cells)
    lhs = (modal_rates(op)[:, cells][None] + 1j * op.rho * orbit.omega[:, None, None]) * w
    rhs = -op.mhat[None, :, None] * orbit.g_level[:, None, cells]
    assert np.abs(lhs - rhs).max() <= 1e-13 * np.abs(rhs).max()
    # the mean against extended precision: the same sum with long doubles
    L = np.longdouble
    nu = L(op.mu) * op.lam.astype(L)[:, None] / op.R_cell.astype(L)[None, :] ** 2
    exact0 = (2 * L(np.pi) * op.R_cell.astype(L)[None, :] ** 2 * op.mhat.astype(L)[:, None] ** 2 / nu).sum(axis=0)
    err_new = float(np.abs(sigma[0] - exact0).max() / np.abs(exact0).max())
    err_z = float(np.abs(by_z[0] - exact0).max() / np.abs(exact0).max())
    assert err_new <= 4e-16 * op.lam.size and err_new <= err_z


def test_the_modes_at_a_few_times_are_the_sums_over_every_cell(monkeypatch):
    """modes_at (chunks of cells, real arithmetic) and σ against the harmonics of every cell
    summed by at() and σ in one chunk: the same numbers to round-off, whatever the chunking."""
    from pipeline.model import network_orbit

    problem = _pressure_driven_taper(20.0)
    orbit = NetworkOrbit(NetworkOperator(problem, {n: 8 for n in problem.names}, 9, "spectral", 0.01), 1.0)
    t = np.array([0.013, 0.5, 0.77])
    every = np.arange(orbit.op.num.n_cells)
    by_sums = orbit.at(orbit.modes(every), t)
    whole = orbit.modes_at(t)
    sigma = network_orbit.modal_sums(orbit.op, orbit.nu, orbit.op.rho * orbit.omega)
    assert np.abs(whole - by_sums).max() <= 1e-13 * np.abs(by_sums).max()
    per_cell = (orbit.K + 1) * max(orbit.op.lam.size, 2 * t.size)
    monkeypatch.setattr(network_orbit, "CHUNK_VALUES", 5 * per_cell)  # five cells a chunk, a short last one
    assert len(network_orbit._cell_chunks(every.size, per_cell)) == -(-every.size // 5) > 1 and every.size % 5
    assert np.abs(orbit.modes_at(t) - by_sums).max() <= 1e-13 * np.abs(by_sums).max()
    assert np.abs(orbit.modes_at(t, every[5:]) - by_sums[:, :, 5:]).max() <= 1e-13 * np.abs(by_sums).max()
    chunked = network_orbit.modal_sums(orbit.op, orbit.nu, orbit.op.rho * orbit.omega)
    assert np.abs(chunked - sigma).max() <= 1e-14 * np.abs(sigma).max()


def test_the_mid_profiles_from_harmonics_are_the_profiles_of_the_levels():
    """The semi-discrete run takes the sum and the difference of every vessel's two mid cells'
    modal velocities (and the mid node's net inflow) to the output times from their harmonics,
    then v_z and v_r; the same from the modal velocities at the output times (the stepped run's
    order: levels first, then profiles and v_r) to round-off."""
    problem = _pressure_driven_taper(20.0)
    num = Numerics(1.0, 8, 9, 0.01, 0.01, 0.25, 0.0, start="periodic", radial_basis="spectral")
    sim = NetworkSimulation(problem, num, {n: 8 for n in problem.names}, periodic_solution="semi-discrete")
    res = sim.run()
    op, nb, orbit = sim.op, sim.op.num, sim.orbit
    V = len(problem.segments)
    mids = np.array([[nb.cell_start[v] + nb.cells[v] // 2 - 1, nb.cell_start[v] + nb.cells[v] // 2] for v in range(V)])
    t = res.time_s
    w = orbit.at(orbit.modes(mids.ravel()), t)  # (L, n_free, 2V)
    full = np.zeros((op.basis.n_nodes, t.size, V, 2))
    full[: op.phi.shape[0]] = np.einsum("ri,lic->rlc", op.phi, w).reshape(-1, t.size, V, 2)
    q = orbit.at(orbit.q[:, mids.ravel()], t).reshape(t.size, V, 2)
    centre = np.array([nb.node_start[v] + nb.cells[v] // 2 for v in range(V)])
    deta = (q[..., 0] - q[..., 1]) / op.W[centre]
    dz = np.array([s.vessel.length_m / nb.cells[v] for v, s in enumerate(problem.segments)])[:, None]
    vr = sim._vr(full, op.R_cell[mids.ravel()].reshape(V, 2), dz, deta[..., None])[..., 0]
    for v, name in enumerate(problem.names):
        vz = 0.5 * (full[:, :, v, 0] + full[:, :, v, 1]).T
        got = res.vessels[name]
        assert np.abs(got.vz_mid_m_s - vz).max() <= 1e-13 * np.abs(vz).max()
        # v_r is a difference of the axial velocity's integrals, each of size R |v_z|/Δz: round-off
        # relative to that
        scale = problem.segments[v].vessel.radius_m / dz[v, 0] * np.abs(vz).max()
        assert np.abs(got.vr_mid_m_s - vr[:, :, v].T).max() <= 1e-13 * scale


def test_a_semi_discrete_network_run_imports_no_scipy(tmp_path):
    """`pipeline simulate` of an imported openBF model (the bifurcation; semi-discrete periodic
    state, the import's default): SciPy (a sixth of ADAN56's whole run) stays out of the process,
    and so do the free boundary's modules; the radial eigenbases come from the table SciPy wrote."""
    import subprocess
    import sys
    from pathlib import Path

    model = Path(__file__).parent / "data" / "openbf-models" / "ibif.yaml"
    assert cli.main(["import-openbf", str(model), "--out", str(tmp_path / "cfg")]) == 0
    cfg = next((tmp_path / "cfg").glob("*.toml"))
    probe = (
        "import sys; from pipeline import cli; "
        f"cli.main(['simulate', {str(cfg)!r}, '--out', sys.argv[1], '--quiet']); "
        "print(sorted(m for m in ('scipy', 'pipeline.model.free_boundary', 'pipeline.model.network_free_boundary')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe, str(tmp_path / "run")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["periodicity"]["solution"] == "semi-discrete"


def test_the_eigenbases_of_the_table_are_scipys():
    """network_operator.EIGEN_TABLE (tools/radial_eigen_table.py): every spectral basis of 3 to
    40 nodes is in it, its (Λ, Φ) solve K₁Φ = M₁ΦΛ with Φᵀ M₁ Φ = I and are SciPy's eigh's (to
    the last bit on the machine that wrote the table; to round-off on another LAPACK); a basis
    the table does not hold (P1) gets SciPy's own."""
    import scipy.linalg

    from pipeline.model import network_operator as no

    for n in range(3, 41):
        _, M1, K1, _ = no.unit_basis("spectral", n, True)
        lam, phi = no.generalized_eigh(K1, M1)
        assert f"{no.eigen_key(K1, M1)}_lam" in no._eigen_table
        ref_lam, ref_phi = scipy.linalg.eigh(K1, M1)
        assert np.abs(lam - ref_lam).max() <= 1e-12 * np.abs(ref_lam).max()
        signs = np.sign(np.sum(phi * ref_phi, axis=0))
        assert np.abs(phi - ref_phi * signs).max() <= 1e-10 * np.abs(ref_phi).max()
        assert np.abs(K1 @ phi - M1 @ phi * lam).max() <= 1e-9 * np.abs(K1).max() * np.abs(phi).max()
        assert np.abs(phi.T @ M1 @ phi - np.eye(n - 1)).max() <= 1e-10
    _, M1, K1, _ = no.unit_basis("p1", 12, True)
    assert f"{no.eigen_key(K1, M1)}_lam" not in no._eigen_table
    lam, phi = no.generalized_eigh(K1, M1)
    assert np.array_equal(lam, scipy.linalg.eigh(K1, M1)[0])
