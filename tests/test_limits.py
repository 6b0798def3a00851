"""Limits with exact answers: Poiseuille flow, the elastic line, the viscoelastic loop and
the discrete energy balance of the reduced model (the analogue of Prop. 3.4)."""

import math

import numpy as np
import pytest
from helpers import defaults, exact_for, fluid, numerics, run, sine, start_from_exact, vessel

from pipeline.model import FourierPressure, ModelOptions, Problem, Simulation
from pipeline.model.axial import AxialGrid
from pipeline.model.coupled import CoupledSystem, StepSources
from pipeline.model.radial import RadialMesh, SymTridiagonal
from pipeline.model.stepping import step


@pytest.mark.parametrize("scheme", ["second-order", "douglas-rachford"])
def test_steady_poiseuille_flow_with_linear_pressure(scheme):
    # a viscous fluid (0.5 Pa s, synthetic) so that the viscous time R^2/nu is short
    v, f = vessel(), fluid(viscosity_pa_s=0.5)
    p0, pl = 2000.0, 1000.0
    pr = Problem(v, f, FourierPressure(1.0, p0), FourierPressure(1.0, pl))
    # Douglas-Rachford's steady state does not depend on its step (the splitting's fixed point
    # is the unsplit steady problem's; tests/test_corrections.py::_steady): 10 ms steps
    dt = 2e-3 if scheme == "second-order" else 1e-2
    res, sim = run(pr, numerics(3.0, 16, 17, dt, out=0.1), scheme=scheme)
    R, L, mu = v.radius_m, v.length_m, f.viscosity_pa_s
    q_exact = math.pi * R**4 * (p0 - pl) / (8 * mu * L)
    assert res.probes["flow_mid_m3_s"][-1] == pytest.approx(q_exact, rel=1e-3)
    assert res.probes["pressure_mid_pa"][-1] == pytest.approx(0.5 * (p0 + pl), rel=1e-9)
    obs = sim.observe()
    assert np.allclose(obs["pressure_pa"], p0 + (pl - p0) * sim.axial.z / L, rtol=1e-8)
    assert np.allclose(obs["eta_m"], obs["pressure_pa"] / v.stiffness_pa_m, rtol=1e-8)
    # the profile is the parabola up to the P1 error of this 17-node mesh (O(h^2), ~0.5 %)
    vz = res.vz_mid_m_s[-1]
    parabola = (p0 - pl) / (4 * mu * L) * (R**2 - res.r_m**2)
    assert np.abs(vz - parabola).max() < 1e-2 * parabola.max()
    assert vz[-1] == 0.0
    assert np.abs(res.vr_mid_m_s[-1]).max() < 1e-9


def test_elastic_wall_gives_a_straight_line_of_slope_c():
    pr = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    res, _ = run(pr, defaults(pr, 2.0))
    eta, p = res.probes["eta_mid_m"], res.probes["pressure_mid_pa"]
    slope, icpt = np.polyfit(eta, p, 1)
    assert slope == pytest.approx(pr.vessel.stiffness_pa_m, rel=1e-10)
    assert np.abs(p - slope * eta - icpt).max() < 1e-8 * np.abs(p).max()


def _loop_area(x, y):
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_viscoelastic_loop_area_matches_the_exact_periodic_solution():
    pr = Problem(vessel(wall_viscosity_pa_s=2.0e3), fluid(), sine(4000.0), sine(2000.0))
    ex = exact_for(pr)
    sim = Simulation(pr, defaults(pr, 2.0, output_interval_s=1e-3), ModelOptions(()))
    start_from_exact(sim, ex)
    res = sim.run()
    last = res.time_s > 1.0 + 1e-9  # one period, without repeating the first point
    area = _loop_area(res.probes["eta_mid_m"][last], res.probes["pressure_mid_pa"][last])
    exact = ex.loop_area_pa_m(pr.vessel.length_m / 2)
    assert exact > 0
    assert area == pytest.approx(exact, rel=2e-3)
    # the elastic wall has no loop
    el = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    assert exact_for(el).loop_area_pa_m(0.17) == 0.0


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_discrete_energy_balance_closes(wall):
    """Crank-Nicolson conserves the discrete analogue of Prop. 3.4 exactly:

    d/dt [ (rho/2) int |v|^2 dV + pi R C int eta^2 dz ]
      + 2 pi mu int int r |dv/dr|^2 dr dz + 2 pi R D int |deta/dt|^2 dz
      = P_0 Q(0) - P_L Q(L).
    """
    v, f = vessel(wall_viscosity_pa_s=wall, young_modulus_pa=3e5), fluid()
    ax, rad, dt = AxialGrid(v.length_m, 16), RadialMesh(v.radius_m, 17), 2e-3
    C, D, R, rho, mu = v.stiffness_pa_m, v.damping_pa_s_m, v.radius_m, f.density_kg_m3, f.viscosity_pa_s
    sysm = CoupledSystem(C, D, R, rho, mu, ax, rad, dt, "second-order")
    st = sysm.rest_state()
    mass, stiff = SymTridiagonal(*rad.mass), SymTridiagonal(*rad.stiff)
    vol = ax.volume[1:-1]

    def energy(state):
        ke = 0.5 * rho * 2 * math.pi * ax.dz * float(np.sum(state.vel * mass.matvec(state.vel)))
        return ke + math.pi * R * C * float(np.sum(vol * state.eta[1:-1] ** 2))

    inlet, outlet = sine(4000.0, 3.0), sine(1500.0, 3.0)
    e_old, worst, scale = energy(st), 0.0, 0.0
    for n in range(300):
        b0 = np.array([inlet(n * dt), outlet(n * dt)])
        b1 = np.array([inlet((n + 1) * dt), outlet((n + 1) * dt)])
        vel_old, eta_old = st.vel.copy(), st.eta.copy()
        rep = step(sysm, st, StepSources(end_new=b1, end_mid=0.5 * (b0 + b1)))
        vh = 0.5 * (vel_old + st.vel)
        diss = 2 * math.pi * mu * ax.dz * float(np.sum(vh * stiff.matvec(vh)))
        diss += 2 * math.pi * R * D * float(np.sum(vol * ((st.eta[1:-1] - eta_old[1:-1]) / dt) ** 2))
        work = rep.p_mid[0] * rep.q_mid_cells[0] - rep.p_mid[-1] * rep.q_mid_cells[-1]
        e_new = energy(st)
        resid = (e_new - e_old) / dt + diss - work
        worst = max(worst, abs(resid))
        scale = max(scale, abs(work), abs(diss))
        e_old = e_new
    assert scale > 0
    assert worst < 1e-9 * scale, (worst, scale)
