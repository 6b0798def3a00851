"""End conditions other than the paper's pressures: flow, resistance and the three-element
Windkessel, against answers known exactly (svOneDSolver's steady tests, the periodic solution
extended to these ends), observed orders, and the mass and energy balances."""

import dataclasses
import functools
import math

import numpy as np
import pytest
from helpers import fit_order, fluid, last_cycle_errors, shared_array, vessel

from pipeline.model import (
    FlowEnd,
    FourierPressure,
    ModelOptions,
    Numerics,
    ParameterError,
    PeriodicSolution,
    Problem,
    ResistanceEnd,
    Simulation,
    WindkesselEnd,
)
from pipeline.model.axial import AxialGrid
from pipeline.model.coupled import CoupledSystem, StepSources
from pipeline.model.ends import BoundEnd
from pipeline.model.radial import RadialMesh, SymTridiagonal
from pipeline.model.resolution import default_numerics
from pipeline.model.stepping import step

# svOneDSolver tests/cases/tube_r.in and tube_rcr.in (SimVascular, see shared/benchmarks):
# Q = 100 cm^3/s through L = 10 cm of unit cross-section, mu = 0.04 P, rho = 1.06 g/cm^3,
# R = 50 + 50 (or R1 = 50, C = 0.001, R2 = 50) in CGS; inlet 11005.30965, outlet 10000 dyn/cm^2.
DYN_CM2 = 0.1  # Pa
CGS_RESISTANCE = 0.1 / 1e-6  # dyn s/cm^5 -> Pa s/m^3
CGS_COMPLIANCE = 1e-6 / 0.1  # cm^5/dyn -> m^3/Pa
SV_Q = 100e-6  # m^3/s
SV_P_IN, SV_P_OUT = 11005.30965 * DYN_CM2, 10000.0 * DYN_CM2


def _sv_problem(outlet):
    # quasi-rigid: E large enough that the wall barely moves (the test's k = 1e15 in CGS)
    v = vessel(radius_m=math.sqrt(1e-4 / math.pi), length_m=0.1, wall_thickness_m=1e-3, young_modulus_pa=1e12)
    f = fluid(density_kg_m3=1060.0, viscosity_pa_s=0.004)
    return Problem(v, f, FlowEnd(FourierPressure(1.0, SV_Q), "inlet"), outlet)


SV_OUTLETS = {
    "tube_r": ResistanceEnd(100.0 * CGS_RESISTANCE),
    "tube_rcr": WindkesselEnd(50.0 * CGS_RESISTANCE, 0.001 * CGS_COMPLIANCE, 50.0 * CGS_RESISTANCE),
}


@pytest.mark.parametrize("case", list(SV_OUTLETS))
def test_steady_flow_into_a_resistance_or_windkessel_matches_svonedsolver(case):
    """The outlet pressure is exact (mass balance and the outlet law); the inlet pressure's
    error is the radial P1 error of the Poiseuille conductance, converging at order 2."""
    errors = []
    levels = (9, 17, 33, 65)
    for nr in levels:
        pr = _sv_problem(SV_OUTLETS[case])
        sim = Simulation(pr, Numerics(1.0, 8, nr, 0.1, 0.1, 1.0, 1.0, start="periodic"), ModelOptions(()))
        res = sim.run()
        p_in, p_out = res.probes["pressure_inlet_pa"][-1], res.probes["pressure_outlet_pa"][-1]
        assert p_out == pytest.approx(SV_P_OUT, rel=1e-9)
        assert res.probes["flow_inlet_m3_s"][-1] == pytest.approx(SV_Q, rel=1e-12)
        assert res.probes["flow_outlet_m3_s"][-1] == pytest.approx(SV_Q, rel=1e-9)
        if case == "tube_rcr":  # the capacitor holds R2 Q
            assert res.probes["windkessel_pressure_pa"][-1] == pytest.approx(50.0 * CGS_RESISTANCE * SV_Q, rel=1e-9)
        errors.append(abs(p_in - SV_P_IN) / SV_P_IN)
    assert errors[-1] < 2e-5, errors
    assert fit_order([1.0 / (n - 1) for n in levels], errors) == pytest.approx(2.0, abs=0.1)


def _flow_windkessel(wall=0.0, mu=3.5e-3, quiet=False):
    """The latex tube (Table 4.1) driven by a synthetic flow into a Windkessel whose R1 is
    the tube's characteristic impedance."""
    v, f = vessel(wall_viscosity_pa_s=wall), fluid(viscosity_pa_s=mu)
    c = math.sqrt(v.radius_m * v.stiffness_pa_m / (2 * f.density_kg_m3))
    zc = f.density_kg_m3 * c / (math.pi * v.radius_m**2)
    if quiet:  # Q = A (1 - cos)^2: value and three derivatives zero at t = 0 (clean orders)
        q = FourierPressure(2.0, 1.5e-4, (-2e-4, 0.5e-4), ())
    else:
        q = FourierPressure(1.0, 2e-4, (1e-4, -3e-5), (5e-5, 2e-5))
    return Problem(v, f, FlowEnd(q, "inlet"), WindkesselEnd(zc, 1e-8, 2e7, venous_pressure_pa=0.0))


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_flow_inlet_windkessel_outlet_matches_the_exact_periodic_solution(wall):
    """Started from rest (a viscous fluid so that the transient decays), the solution reaches
    the exact periodic state, each harmonic with the outlet impedance R1 + R2/(1 + iωR2C)."""
    pr = _flow_windkessel(wall, mu=3.5e-2)
    ex = PeriodicSolution(pr.vessel, pr.fluid, 1.0, pr.inlet, pr.outlet)
    # from rest, as said (the default start is the periodic state since it exists)
    res = Simulation(pr, default_numerics(pr, 12.0, start="rest"), ModelOptions(())).run()
    err = last_cycle_errors(res, ex, 1.0)
    for key in ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s", "vz"):
        assert err[key] < 1e-3, err
    t = res.time_s[res.time_s > 11.0]
    wk = ex.windkessel_pressure_pa(t)
    assert np.abs(res.probes["windkessel_pressure_pa"][res.time_s > 11.0] - wk).max() < 1e-3 * np.ptp(wk)
    # and the prescribed inflow is met exactly at the inlet
    q = pr.inlet.waveform(res.time_s)
    assert np.abs(res.probes["flow_inlet_m3_s"] - q).max() < 1e-14 * np.abs(q).max()


def test_periodic_start_matches_the_exact_solution_at_the_default_resolution():
    pr = _flow_windkessel()
    ex = PeriodicSolution(pr.vessel, pr.fluid, 1.0, pr.inlet, pr.outlet)
    res = Simulation(pr, default_numerics(pr, 1.0, start="periodic"), ModelOptions(())).run()
    err = last_cycle_errors(res, ex, 1.0)
    assert max(err["eta_mid_m"], err["pressure_mid_pa"], err["flow_mid_m3_s"]) < 1e-4, err
    assert err["vz"] < 1e-3, err


STUDIES = {
    "z": ([8, 16, 32, 64], lambda n: (n, 33, 1e-3)),
    "r": ([9, 17, 33, 65], lambda n: (32, n, 1e-3)),
    "t": ([4e-3, 2e-3, 1e-3, 5e-4], lambda dt: (32, 33, dt)),
}


def _level(nz: int, nr: int, dt: float) -> np.ndarray:
    """The judged series of one level: the z, r and t studies share their finest but one
    (32 cells, 33 nodes, 1 ms), run once for the session (:func:`shared_array`)."""
    pr = _flow_windkessel(quiet=True)
    pr = Problem(dataclasses.replace(pr.vessel, young_modulus_pa=2e5), pr.fluid, pr.inlet, pr.outlet)
    res = Simulation(pr, Numerics(0.5, nz, nr, dt, 4e-3, 0.5, 0.5), ModelOptions(())).run()
    i = np.searchsorted(res.time_s, 0.05)
    return np.concatenate(
        [
            res.probes["eta_mid_m"][i:] / 1e-4,
            res.probes["flow_mid_m3_s"][i:] / 1e-5,
            res.probes["pressure_outlet_pa"][i:] / 1e3,
            res.probes["windkessel_pressure_pa"][i:] / 1e3,
        ]
    )


@pytest.mark.parametrize("direction", list(STUDIES))
def test_observed_orders_with_a_flow_inlet_and_a_windkessel(direction, shared_once):
    levels, build = STUDIES[direction]
    out = []
    for lv in levels:
        nz, nr, dt = build(lv)
        out.append(shared_array(shared_once, f"ends-orders-{nz}-{nr}-{dt!r}", functools.partial(_level, nz, nr, dt)))
    diffs = [float(np.max(np.abs(a - b))) for a, b in zip(out[:-1], out[1:], strict=True)]
    h = [1.0 / (lv - 1) if direction == "r" else (1.0 / lv if direction == "z" else lv) for lv in levels[:-1]]
    assert fit_order(h, diffs) == pytest.approx(2.0, abs=0.25), diffs


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_mass_and_energy_balances_close_with_a_windkessel(wall):
    """Crank–Nicolson conserves the discrete mass and energy with flux ends exactly:

    sum 2 pi R V_j (eta^{n+1} - eta^n)/dt = Q_in - Q_out,
    d/dt [KE + pi R C sum V eta^2 + C_w P_c^2 / 2] + (viscous + wall dissipation)
      + R1 Q_out^2 + (P_c^theta)^2 / R2 = P_in Q_in     (venous pressure 0)."""
    v, f = vessel(wall_viscosity_pa_s=wall, young_modulus_pa=3e5), fluid()
    ax, rad, dt = AxialGrid(v.length_m, 16), RadialMesh(v.radius_m, 17), 2e-3
    q = FourierPressure(3.0, 1e-4, (0.0,), (1e-4,))
    wk = WindkesselEnd(2e7, 1e-9, 5e7)
    ends = (BoundEnd(FlowEnd(q, "inlet"), dt, 0.5), BoundEnd(wk, dt, 0.5))
    C, D, R, rho, mu = v.stiffness_pa_m, v.damping_pa_s_m, v.radius_m, f.density_kg_m3, f.viscosity_pa_s
    sysm = CoupledSystem(C, D, R, rho, mu, ax, rad, dt, "second-order", ends)
    st = sysm.rest_state()
    mass, stiff = SymTridiagonal(*rad.mass), SymTridiagonal(*rad.stiff)
    vol = ax.volume

    def energy(state):
        ke = 0.5 * rho * 2 * math.pi * ax.dz * float(np.sum(state.vel * mass.matvec(state.vel)))
        return ke + math.pi * R * C * float(np.sum(vol * state.eta**2)) + 0.5 * wk.compliance_m3_pa * state.ends[1] ** 2

    e_old, worst_e, worst_m, scale = energy(st), 0.0, 0.0, 0.0
    for n in range(300):
        d = ends[0].offsets(np.array([n, n + 1]) * dt)[0]
        vel_old, eta_old, pc_old = st.vel.copy(), st.eta.copy(), st.ends[1]
        rep = step(sysm, st, StepSources(end_new=np.zeros(2), end_mid=np.zeros(2), end_b=np.array([d, 0.0])))
        assert rep is not None
        q_in, q_out = -rep.q_out[0], rep.q_out[1]
        dvol = 2 * math.pi * R * float(np.sum(vol * (st.eta - eta_old))) / dt
        worst_m = max(worst_m, abs(dvol - (q_in - q_out)))
        vh = 0.5 * (vel_old + st.vel)
        diss = 2 * math.pi * mu * ax.dz * float(np.sum(vh * stiff.matvec(vh)))
        diss += 2 * math.pi * R * D * float(np.sum(vol * ((st.eta - eta_old) / dt) ** 2))
        pc_mid = 0.5 * (pc_old + st.ends[1])
        diss += wk.proximal_resistance_pa_s_m3 * q_out**2 + pc_mid**2 / wk.distal_resistance_pa_s_m3
        work = rep.p_mid[0] * q_in
        e_new = energy(st)
        worst_e = max(worst_e, abs((e_new - e_old) / dt + diss - work))
        scale = max(scale, abs(work), abs(diss))
        e_old = e_new
    assert scale > 0
    assert worst_m < 1e-12 * abs(q.mean_pa)
    assert worst_e < 1e-9 * scale, (worst_e, scale)


def test_pairs_and_sides_that_are_ill_posed_are_refused():
    v, f = vessel(), fluid()
    q = FlowEnd(FourierPressure(1.0, 1e-4), "inlet")
    with pytest.raises(ParameterError, match="flow at both ends"):
        Problem(v, f, q, FlowEnd(FourierPressure(1.0, 1e-4), "outlet"))
    with pytest.raises(ParameterError, match="allowed at the inlet"):
        Problem(v, f, ResistanceEnd(1e7, side="inlet"), q)
    for bad in (dict(resistance_pa_s_m3=0.0), dict(resistance_pa_s_m3=-1.0), dict(resistance_pa_s_m3=math.nan)):
        with pytest.raises(ParameterError, match="resistance_pa_s_m3"):
            ResistanceEnd(**bad)
    with pytest.raises(ParameterError, match="compliance_m3_pa"):
        WindkesselEnd(1e7, 0.0, 1e8)
