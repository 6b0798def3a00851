"""The radial discretisations: P1 elements and the spectral basis in x = (r/R)^2.

The spectral basis is exact for polynomials in x, converges spectrally to the Womersley
profile and its wall shear, and reaches the accuracy of the P1 default with about a quarter
of the nodes; the time scheme keeps its invariants on it."""

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers import exact_for, fluid, last_cycle_errors, quiet_start, sine, vessel

from pipeline.model import ModelOptions, Numerics, Problem, Simulation
from pipeline.model.exact import _I32, _bessel_ratio
from pipeline.model.radial import RadialMesh, SpectralRadial, TridiagonalSPD


@pytest.mark.parametrize("n", [3, 5, 9, 17])
def test_spectral_primitives_are_exact_for_polynomials_in_x(n):
    R = 0.011
    b = SpectralRadial(R, n)
    x = (b.r / R) ** 2
    deg = min(n - 1, 3)
    f = x**deg  # a polynomial of the basis's degree or less
    # the r-derivative 2r/R^2 f'(x), the cumulative integral (R^2/2) x^{deg+1}/(deg+1), the load
    g = b.gradient_nodes(f[:, None])[:, 0]
    assert np.allclose(g, 2 * b.r / R**2 * deg * x ** max(deg - 1, 0), rtol=1e-12, atol=1e-12 * np.abs(g).max())
    integral = b.cumulative_r_integral(f[:, None])[:, 0]
    assert np.allclose(integral, 0.5 * R**2 * x ** (deg + 1) / (deg + 1), rtol=1e-12, atol=1e-20)
    assert b.load_full @ f == pytest.approx(0.5 * R**2 / (deg + 1), rel=1e-13)
    # Galerkin matrices: symmetric, M positive definite, K positive semi-definite with the constants in its kernel
    M, K = b.mass_full_matrix, b.stiff_full_matrix
    assert np.allclose(M, M.T) and np.allclose(K, K.T)
    assert np.linalg.eigvalsh(M).min() > 0
    assert np.abs(K @ np.ones(n)).max() < 1e-12 * np.abs(K).max()


def _womersley_error(basis, n, alpha):
    """Profile and wall-shear errors of one harmonic of the Galerkin problem,
    (i w rho M + mu K) v = -G m, against the Womersley solution (R = rho = mu = G = 1)."""
    w = alpha**2
    b = basis(1.0, n)
    v = b.complex_solve(np.array([1j * w]), np.array([1.0 + 0j]), -b.load[None].astype(complex))[0]
    full = np.concatenate([v, [0.0]])
    k = _I32 * alpha
    exact = -(1 - _bessel_ratio(0, k, b.r, 1.0)) / (1j * w)
    # wall shear by the consistent reaction R v_r(R) = i w (m . v) + R^2/2 (mu = rho = R = G = 1)
    shear = 1j * w * (b.load @ v) + 0.5
    shear_exact = k * _bessel_ratio(1, k, np.array([1.0]), 1.0)[0] / (1j * w) * (-1)
    return np.abs(full - exact).max() / np.abs(exact).max(), abs(shear - shear_exact) / abs(shear_exact)


def test_spectral_basis_converges_spectrally_to_the_womersley_profile_and_wall_shear():
    for alpha in (5.0, 15.0, 30.0):
        errs = [_womersley_error(SpectralRadial, n, alpha) for n in (9, 13, 17, 21, 25)]
        profile = [e[0] for e in errs]
        # faster than any power: each 4 nodes divide the error by at least 10 until round-off
        for a, b in zip(profile[:-1], profile[1:], strict=True):
            assert b < max(a / 10, 1e-12), (alpha, profile)
        assert errs[-1][1] < 1e-9, (alpha, errs)


def test_spectral_basis_matches_the_p1_default_with_a_quarter_of_the_nodes():
    """At the latex tube's Womersley number (14.7 at 1 Hz) the P1 default had 76 nodes; 19
    spectral nodes (a quarter) are far more accurate in the profile and the wall shear, and
    the default rule's 12 already are."""
    p1 = _womersley_error(RadialMesh, 76, 14.7)
    for n in (12, 19):
        sp = _womersley_error(SpectralRadial, n, 14.7)
        assert sp[0] < p1[0] / 10 and sp[1] < p1[1] / 10, (n, sp, p1)


def test_default_resolution_meets_the_target_with_the_spectral_basis():
    """The shipped default (spectral, its node rule) against the exact periodic solution:
    every error below the resolution's target (2e-4); v_z's is now the time step's
    ((ωΔt)²/12 ≈ 8e-5 at 5 ms), no longer the profile's."""
    from pipeline.model.resolution import default_numerics

    pr = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    num = default_numerics(pr, 2.0, start="periodic")
    assert num.radial_basis == "spectral" and num.radial_nodes <= 19
    err = last_cycle_errors(Simulation(pr, num, ModelOptions(())).run(), exact_for(pr), 1.0)
    assert max(err["vz"], err["flow_mid_m3_s"], err["eta_mid_m"], err["pressure_mid_pa"]) < 2e-4, err


def test_energy_balance_and_blocked_schedule_hold_on_the_spectral_basis():
    """Crank–Nicolson conserves the discrete energy for any symmetric M, K: checked through
    the scheme's own step reports; and the blocked schedule equals the step-by-step one."""
    from pipeline.model.axial import AxialGrid
    from pipeline.model.coupled import CoupledSystem, StepSources
    from pipeline.model.stepping import step

    v, f = vessel(wall_viscosity_pa_s=1e3, young_modulus_pa=3e5), fluid()
    ax, rad, dt = AxialGrid(v.length_m, 16), SpectralRadial(v.radius_m, 11), 2e-3
    C, D, R, rho, mu = v.stiffness_pa_m, v.damping_pa_s_m, v.radius_m, f.density_kg_m3, f.viscosity_pa_s
    sysm = CoupledSystem(C, D, R, rho, mu, ax, rad, dt, "second-order")
    st = sysm.rest_state()
    M, K = rad.combination(1.0, 0.0), rad.combination(0.0, 1.0)
    vol = ax.volume[1:-1]

    def energy(s):
        ke = 0.5 * rho * 2 * math.pi * ax.dz * float(np.sum(s.vel * M.matvec(s.vel)))
        return ke + math.pi * R * C * float(np.sum(vol * s.eta[1:-1] ** 2))

    inlet, outlet = sine(4000.0, 3.0), sine(1500.0, 3.0)
    e_old, worst, scale = energy(st), 0.0, 0.0
    for n in range(200):
        b0 = np.array([inlet(n * dt), outlet(n * dt)])
        b1 = np.array([inlet((n + 1) * dt), outlet((n + 1) * dt)])
        vel_old, eta_old = st.vel.copy(), st.eta.copy()
        rep = step(sysm, st, StepSources(end_new=b1, end_mid=0.5 * (b0 + b1)))
        vh = 0.5 * (vel_old + st.vel)
        diss = 2 * math.pi * mu * ax.dz * float(np.sum(vh * K.matvec(vh)))
        diss += 2 * math.pi * R * D * float(np.sum(vol * ((st.eta[1:-1] - eta_old[1:-1]) / dt) ** 2))
        work = rep.p_mid[0] * rep.q_mid_cells[0] - rep.p_mid[-1] * rep.q_mid_cells[-1]
        e_new = energy(st)
        worst = max(worst, abs((e_new - e_old) / dt + diss - work))
        scale = max(scale, abs(work), abs(diss))
        e_old = e_new
    assert worst < 1e-9 * scale
    pr = Problem(vessel(wall_viscosity_pa_s=500.0), fluid(), quiet_start(3000.0, 3.0), sine(1000.0, 2.0))
    num = Numerics(0.151, 16, 11, 1e-3, 2e-3, 0.05, 0.05, radial_basis="spectral")
    out = []
    for per_step in (False, True):
        sim = Simulation(pr, num, ModelOptions(("delta", "epsilon")))
        sim.per_step, sim.block_steps = per_step, 16
        out.append(sim.run())
    for c in out[0].probes:
        a, b = out[0].probes[c], out[1].probes[c]
        assert np.abs(a - b).max() <= 1e-11 * max(np.abs(b).max(), 1e-300), c


@pytest.mark.parametrize("direction", ["z", "t"])
def test_observed_orders_in_z_and_t_on_the_spectral_basis(direction):
    from helpers import fit_order

    pr = Problem(vessel(young_modulus_pa=2e5), fluid(), quiet_start(1500.0, 2.0), quiet_start(1000.0, 2.0))
    levels = [8, 16, 32, 64] if direction == "z" else [4e-3, 2e-3, 1e-3, 5e-4]
    out = []
    for lv in levels:
        nz, dt = (lv, 1e-3) if direction == "z" else (32, lv)
        res = Simulation(pr, Numerics(0.5, nz, 17, dt, 4e-3, 0.5, 0.5, radial_basis="spectral"), ModelOptions(())).run()
        out.append(np.concatenate([res.probes["eta_mid_m"] / 1e-4, res.probes["flow_mid_m3_s"] / 1e-5]))
    diffs = [float(np.abs(a - b).max()) for a, b in zip(out[:-1], out[1:], strict=True)]
    h = [1 / lv for lv in levels[:-1]] if direction == "z" else levels[:-1]
    assert fit_order(h, diffs) == pytest.approx(2.0, abs=0.25), diffs


@pytest.mark.parametrize("n", [5, 12])
def test_a_rescaled_spectral_basis_is_the_basis_built_on_that_radius(n):
    built, rescaled = SpectralRadial(1.0, n), SpectralRadial(0.011, n).rescaled(1.0)
    for name in ("r", "mass_full_matrix", "stiff_full_matrix", "load_full", "load", "_mass_free", "_stiff_free"):
        np.testing.assert_allclose(getattr(rescaled, name), getattr(built, name), rtol=1e-12, atol=1e-15, err_msg=name)
    v = np.cos(np.arange(n)[:, None] * np.arange(3)[None, :])
    np.testing.assert_allclose(rescaled.gradient_nodes(v), built.gradient_nodes(v), rtol=1e-11, atol=1e-12)
    cum = rescaled.cumulative_r_integral(v)
    np.testing.assert_allclose(cum, built.cumulative_r_integral(v), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rescaled.transport_full_matrix(), built.transport_full_matrix(), rtol=1e-12, atol=1e-14)


def test_a_one_by_one_tridiagonal_system_solves():
    # two axial cells between Dirichlet ends leave one pressure unknown (LAPACK's wrappers refuse
    # the empty off-diagonal)
    a = TridiagonalSPD(np.array([4.0]), np.array([]))
    np.testing.assert_allclose(a.solve(np.array([2.0])), [0.5])
    np.testing.assert_allclose(a.solve(np.array([[2.0, 8.0]])), [[0.5, 2.0]])
    with pytest.raises(np.linalg.LinAlgError):
        TridiagonalSPD(np.array([0.0]), np.array([]))


def test_tridiagonal_solve_through_dense_factors_is_lapacks_to_round_off_and_column_by_column():
    """Small tridiagonal systems are solved through dense factors (no SciPy on a run's
    path): the same solution as LAPACK's pttrs to round-off, and each column's numbers
    independent of the columns solved beside it (a system alone or stacked with its
    corrections), exactly; a larger system or more columns go to LAPACK."""
    from scipy.linalg import lapack

    from pipeline.model import linalg

    rng = np.random.default_rng(3)
    n = 15
    diag, off = 4.0 + rng.random(n), -rng.random(n - 1)
    a = TridiagonalSPD(diag, off)
    d, e, _ = lapack.dpttrf(diag, off)
    b = np.asfortranarray(rng.normal(size=(n, linalg.DENSE_COLUMNS)))
    ref, _ = lapack.dpttrs(d, e, b)
    x = a.solve(b)
    assert np.abs(x - ref).max() <= 1e-14 * np.abs(ref).max()
    for m in range(1, linalg.DENSE_COLUMNS + 1):
        for c in range(m):
            assert np.array_equal(a.solve(np.asfortranarray(b[:, :m]))[:, c], x[:, c])
    assert np.abs(a.solve(b[:, 0]) - ref[:, 0]).max() <= 1e-14 * np.abs(ref).max()
    many = rng.normal(size=(n, 16))
    np.testing.assert_array_equal(a.solve(many), lapack.dpttrs(d, e, many)[0])
    with pytest.raises(np.linalg.LinAlgError):
        TridiagonalSPD(np.array([1.0, 1.0]), np.array([2.0]))


@pytest.mark.parametrize("n", [1, 15, 80])
def test_the_kept_solver_of_a_time_loop_is_solve_bit_for_bit(n):
    """TridiagonalSPD.kept_solver (step_block's pressure solve into kept buffers): after any
    earlier solve, its x is exactly solve(b) for the b written into its buffer, for 1 to 3
    columns through dense factors, on one unknown and through LAPACK beyond DENSE_MAX."""
    rng = np.random.default_rng(5)
    a = TridiagonalSPD(4.0 + rng.random(n), -rng.random(n - 1))
    for m in (1, 2, 3):
        b, solve = a.kept_solver(m)
        assert b.shape == (n, m)
        for _ in range(3):
            data = rng.normal(size=(n, m))
            b[...] = data
            np.testing.assert_array_equal(solve(), a.solve(data))


def test_a_single_vessel_run_imports_neither_scipy_nor_pandas():
    """`pipeline simulate` of the default (spectral) latex tube: SciPy (half the startup and
    a fifth of the memory) and pandas stay out of the process, and so do the modules the
    expansion's run of one vessel does not use (the free boundary, its shooting, the network's
    problem: startup, issue 21)."""
    import subprocess
    import sys

    cfg = Path(__file__).resolve().parent.parent / "experiments" / "simulations" / "texas-heart-latex-tube.toml"
    probe = (
        "import sys; from pipeline import cli; "
        f"cli.main(['simulate', {str(cfg)!r}, '--out', sys.argv[1], '--quiet']); "
        "print(sorted(m for m in ('scipy', 'pandas', 'pipeline.model.free_boundary', 'pipeline.model.shooting',"
        " 'pipeline.model.network', 'pipeline.model.junction') if m in sys.modules))"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", probe, str(Path(tmp) / "o")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
