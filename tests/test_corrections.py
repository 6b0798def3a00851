"""The delta- and epsilon-corrections do what they claim."""

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import fit_order, fluid, numerics, quiet_start, run, sine, vessel

from pipeline.model import FourierPressure, Problem
from pipeline.model.axial import AxialGrid
from pipeline.model.corrections import convective_source, radial_velocity_cells
from pipeline.model.exact import steady_nonlinear
from pipeline.model.radial import RadialMesh


def _steady(amp, scheme, bc):
    # the exact steady solution of the nonlinear free-boundary problem (4.17) is the reference;
    # a viscous fluid (0.5 Pa s, synthetic) makes the steady state quick to reach: after 1 s
    # from rest the errors below are those of 2 s to 0.03 % (fitted orders within 2e-4). The
    # second-order scheme starts on its steady state (the periodic start of a constant forcing)
    # and steps 0.1 s on it: its errors are those of 1 s from rest to 0.03 % (fitted orders
    # within 2e-4: 1.008 2.013 1.822 with the pressure end condition, 1.016 with eta01 = 0);
    # Douglas-Rachford (no periodic start) comes from rest, which keeps the transient tested.
    # Its steady state does not depend on the step (the splitting's fixed point is the
    # unsplit steady problem's) and its backward-Euler substeps damp the transient at least as
    # fast with a longer one: with 10 ms steps (100, not 500) the three errors after 1 s are
    # those of 2 ms steps after 2 s to 1e-6 of their size (measured; 2 ms after 1 s: 4e-5)
    v, f = vessel(), fluid(viscosity_pa_s=0.5)
    pr = Problem(v, f, FourierPressure(1.0, amp), FourierPressure(1.0, amp / 2))
    start, duration, dt = ("periodic", 0.1, 2e-3) if scheme == "second-order" else ("rest", 1.0, 1e-2)
    num = replace(numerics(duration, 32, 17, dt, out=min(0.5, duration)), start=start)
    res, _ = run(pr, num, ("delta",), scheme, delta_boundary=bc)
    ex = steady_nonlinear(v, f, amp, amp / 2, v.length_m / 2)
    e0 = abs(res.probes["eta00_mid_m"][-1] - ex["eta_m"]) / ex["eta_m"]
    e1 = abs(res.probes["eta_mid_m"][-1] - ex["eta_m"]) / ex["eta_m"]
    ef = abs(res.probes["flow_mid_m3_s"][-1] - ex["flow_m3_s"]) / ex["flow_m3_s"]
    return e0, e1, ef


@pytest.mark.parametrize("scheme", ["second-order", "douglas-rachford"])
def test_delta_correction_is_second_order_in_delta_with_the_pressure_end_condition(scheme):
    amps = [4000.0, 8000.0, 16000.0]  # delta = 0.017 .. 0.069
    e0, e1, ef = zip(*[_steady(a, scheme, "pressure") for a in amps], strict=True)
    assert fit_order(amps, e0) == pytest.approx(1.0, abs=0.1)  # zeroth order: error O(delta)
    assert fit_order(amps, e1) == pytest.approx(2.0, abs=0.1)  # corrected: O(delta^2)
    assert fit_order(amps, ef) > 1.7
    assert all(a < b / 5 for a, b in zip(e1, e0, strict=True))


def test_paper_end_condition_eta01_zero_leaves_an_order_delta_error():
    """(5.3) prints eta01 = 0 at the ends; with the total pressure prescribed there, that
    misses the end displacement by eta00^2/R and the correction stays O(delta)."""
    amps = [4000.0, 8000.0, 16000.0]
    e0, e1, _ = zip(*[_steady(a, "second-order", "displacement") for a in amps], strict=True)
    assert fit_order(amps, e1) == pytest.approx(1.0, abs=0.1)


def test_corrections_are_exactly_quadratic_in_the_forcing():
    v, f = vessel(wall_viscosity_pa_s=500.0), fluid()
    out = {}
    for a in (1000.0, 2000.0):
        pr = Problem(v, f, sine(a), sine(0.5 * a))
        res, _ = run(pr, numerics(0.5, 16, 17, 2e-3, out=0.01), ("delta", "epsilon"))
        out[a] = res.probes
    for col in ("eta01_mid_m", "flow01_mid_m3_s", "flow10_mid_m3_s"):
        big, small = out[2000.0][col], out[1000.0][col]
        assert np.abs(small).max() > 0
        assert np.allclose(big, 4 * small, rtol=1e-8, atol=1e-12 * np.abs(big).max()), col
    assert np.allclose(out[2000.0]["eta00_mid_m"], 2 * out[1000.0]["eta00_mid_m"], rtol=1e-10)


def test_radial_velocity_satisfies_the_kinematic_condition_and_mass_conservation():
    pr = Problem(vessel(), fluid(), quiet_start(2000.0), quiet_start(1000.0))
    res, sim = run(pr, numerics(0.3, 16, 17, 1e-3, out=1e-3), ("epsilon",))
    obs = sim.observe()
    deta_dt = sim.system.deta_dt(sim.state0.vel)
    vr = obs["vr_m_s"]
    # v_r(R) = d eta / dt at every interior node, exactly (the discrete mass equation)
    assert np.allclose(vr[-1], deta_dt, rtol=1e-12, atol=1e-15)
    # r v_r -> 0 on the axis: R d eta/dt + int_0^R r dv_z/dz dr = 0 (mass conservation)
    rad, ax = sim.radial, sim.axial
    vz = rad.full(sim.state0.vel)
    flux = rad.cumulative_r_integral((vz[:, 1:] - vz[:, :-1]) / ax.dz)[-1]
    assert np.abs(pr.vessel.radius_m * deta_dt + flux).max() < 1e-12 * np.abs(flux).max()
    # and v_r(R) agrees with the time derivative of the displacement probe
    eta = res.probes["eta00_mid_m"]
    deta = np.gradient(eta, res.time_s)
    assert np.allclose(res.vr_mid_m_s[5:-5, -1], deta[5:-5], rtol=0, atol=2e-3 * np.abs(deta).max())


def test_convective_source_on_a_manufactured_field():
    """v0 = (1 - r^2/R^2)(a + b z): v_r = -b(r/2 - r^3/(4R^2)) and the source of (5.6) is
    f = -rho (v_r dv0/dr + v0 dv0/dz), all in closed form."""
    R, L, rho, a, b = 0.01, 0.2, 1000.0, 0.3, 2.0
    ax = AxialGrid(L, 8)
    errs, vr_errs = [], []
    for n in (9, 17, 33, 65):
        rad = RadialMesh(R, n)
        r = rad.r[:, None]
        z = ax.zc[None, :]
        v0 = (1 - r**2 / R**2) * (a + b * z)
        vr = radial_velocity_cells(rad, ax.cell_derivative(v0))
        vr_exact = -b * (r / 2 - r**3 / (4 * R**2))
        vr_errs.append(np.abs(vr - vr_exact).max() / np.abs(vr_exact).max())
        f_exact = -rho * (vr_exact * (-2 * r / R**2) * (a + b * z) + v0 * (1 - r**2 / R**2) * b)
        load = convective_source(rad, ax, v0, rho)
        load_exact = rad.full_mass_matvec(f_exact)
        errs.append(np.abs(load - load_exact).max() / np.abs(load_exact).max())
    assert vr_errs[-1] < 2e-4
    assert fit_order([1 / 8, 1 / 16, 1 / 32, 1 / 64], vr_errs) > 1.8
    assert fit_order([1 / 8, 1 / 16, 1 / 32, 1 / 64], errs) > 1.8


def test_epsilon_correction_vanishes_for_poiseuille_flow():
    v, f = vessel(), fluid(viscosity_pa_s=0.5)
    pr = Problem(v, f, FourierPressure(1.0, 2000.0), FourierPressure(1.0, 1000.0))
    res, _ = run(pr, numerics(3.0, 16, 17, 2e-3, out=0.1), ("epsilon",))
    q0 = res.probes["flow00_mid_m3_s"][-1]
    # the start-up leaves a trace that decays like the flow transient; steady: v10 -> 0
    assert abs(res.probes["flow10_mid_m3_s"][-1]) < 1e-6 * abs(q0)
    assert math.isfinite(q0)


@pytest.mark.parametrize("scheme,expected", [("second-order", 2.0), ("douglas-rachford", 1.0)])
def test_corrections_converge_in_time_at_the_scheme_order(scheme, expected):
    pr = Problem(vessel(young_modulus_pa=2e5), fluid(), quiet_start(1500.0, 2.0), quiet_start(1000.0, 2.0))
    series = []
    dts = [4e-3, 2e-3, 1e-3, 5e-4]
    for dt in dts:
        res, _ = run(pr, numerics(0.5, 16, 17, dt, out=4e-3), ("delta", "epsilon"), scheme)
        series.append(np.concatenate([res.probes["eta01_mid_m"] / 1e-6, res.probes["flow10_mid_m3_s"] / 1e-7]))
    diffs = [np.abs(a - b).max() for a, b in zip(series[:-1], series[1:], strict=True)]
    assert fit_order(dts[:-1], diffs) == pytest.approx(expected, abs=0.25)


@pytest.mark.parametrize("scheme", ["second-order", "douglas-rachford"])
def test_delta_correction_with_a_flow_inlet_and_a_resistance_outlet_is_second_order_in_delta(scheme):
    """The δ-correction sees the forcing-free law at flux ends (Q⁰¹ = 0 at a flow inlet,
    p⁰¹ = R Q⁰¹ at a resistance). Reference: the exact steady solution of the nonlinear
    problem for the given Q, with p_L = R Q and F(p_0) = F(p_L) + 8 μ Q L / π; the inlet
    pressure the flow needs is the observable (at mid-tube the zeroth order's two O(δ)
    errors, of the law and of the conductance, partly cancel)."""
    from pipeline.model import FlowEnd, ModelOptions, Numerics, ResistanceEnd, Simulation

    v, f = vessel(), fluid(viscosity_pa_s=0.5)
    R, L, C, mu, r_out = v.radius_m, v.length_m, v.stiffness_pa_m, f.viscosity_pa_s, 2.9e7

    def F(p):
        return C**4 * R**8 / (3 * (C * R - p) ** 3)

    flows = [1.7e-5, 3.4e-5, 6.8e-5]  # p_in about 1, 2 and 4 kPa (delta 0.004 to 0.017)
    e0, e1 = [], []
    for q in flows:
        p_out = r_out * q
        p_in = C * R - (C**4 * R**8 / (3 * (F(p_out) + 8 * mu * q * L / math.pi))) ** (1 / 3)
        pr = Problem(v, f, FlowEnd(FourierPressure(1.0, q), "inlet"), ResistanceEnd(r_out))
        start = "periodic" if scheme == "second-order" else "rest"
        # 65 radial nodes: P1 error 4e-5. The periodic start is the steady state to round-off
        # (0.1 s as 1 s and 2 s, errors equal to 1e-13); from rest (Douglas-Rachford) the outlet
        # meets p = R Q to 1e-9 after 2 s. Douglas-Rachford's steady state does not depend on
        # its step (above, _steady): 10 ms steps (200, not 1000) give the errors of 2 ms to
        # 1e-10 of their size, the outlet's p = R Q to 3e-11 (measured)
        end, dt = (0.1, 2e-3) if start == "periodic" else (2.0, 1e-2)
        num = Numerics(end, 16, 65, dt, min(0.5, end), end, end, start=start)
        for corr, errs in (((), e0), (("delta",), e1)):
            res = Simulation(pr, num, ModelOptions(corr, scheme)).run()
            errs.append(abs(res.probes["pressure_inlet_pa"][-1] - p_in) / (p_in - p_out))
            assert res.probes["pressure_outlet_pa"][-1] == pytest.approx(p_out, rel=1e-9)
    assert fit_order(flows, e0) == pytest.approx(1.0, abs=0.15)
    assert fit_order(flows, e1) == pytest.approx(2.0, abs=0.15)
    assert all(a < b / 5 for a, b in zip(e1, e0, strict=True))
