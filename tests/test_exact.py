"""The exact periodic solution of (5.1)-(5.2), and the solver against it.

The solver starts from rest and runs until the start-up transient has decayed (long waves), or
starts on its discrete periodic state (short waves, whose transient needs 25 cycles); the
comparison is over the last cycle at mid-tube, relative to the largest exact value.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from helpers import (
    defaults,
    exact_for,
    fluid,
    last_cycle_errors,
    numerics,
    run,
    sine,
    start_from_exact,
    vessel,
)

from pipeline.model import FourierPressure, Problem, Simulation
from pipeline.model.simulation import ModelOptions


def _problem(**kw):
    v = vessel(**{k: kw.pop(k) for k in list(kw) if k in ("young_modulus_pa", "wall_viscosity_pa_s", "length_m")})
    f = fluid(**{k: kw.pop(k) for k in list(kw) if k in ("viscosity_pa_s",)})
    freq = kw.pop("f_hz", 1.0)
    return Problem(v, f, sine(kw.pop("a_in", 4000.0), freq), sine(kw.pop("a_out", 2000.0), freq))


@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_exact_solution_satisfies_the_equations(wall):
    pr = _problem(wall_viscosity_pa_s=wall)
    ex = exact_for(pr)
    v, fl = pr.vessel, pr.fluid
    R, rho, mu = v.radius_m, fl.density_kg_m3, fl.viscosity_pa_s
    z, t, ht, hz = 0.1, 0.37, 1e-5, 1e-4
    r = np.array([0.0, 0.3 * R, 0.7 * R, R])

    def at(zz, tt):
        return ex.at(zz, [tt], r)

    c = at(z, t)
    dt_ = {k: (at(z, t + ht)[k] - at(z, t - ht)[k]) / (2 * ht) for k in c}
    dz_ = {k: (at(z + hz, t)[k] - at(z - hz, t)[k]) / (2 * hz) for k in c}
    # mass (5.1)_1 and the pressure law (5.2)
    assert dt_["eta_m"][0] + dz_["flow_m3_s"][0] / (2 * math.pi * R) == pytest.approx(
        0, abs=1e-9 * abs(dt_["eta_m"][0]) + 1e-12
    )
    assert c["pressure_pa"][0] == pytest.approx(
        v.stiffness_pa_m * c["eta_m"][0] + v.damping_pa_s_m * dt_["eta_m"][0], rel=1e-6
    )
    # no-slip, and the kinematic condition of v_r (5.5)
    assert abs(c["vz_m_s"][0, -1]) < 1e-12
    assert c["vr_m_s"][0, -1] == pytest.approx(dt_["eta_m"][0], rel=1e-6)
    # momentum (5.1)_2 at an interior radius, by finite differences in r
    hr = 1e-6
    rr = np.array([0.5 * R - hr, 0.5 * R, 0.5 * R + hr])
    vv = ex.at(z, [t], rr)["vz_m_s"][0]
    lap = (vv[2] - 2 * vv[1] + vv[0]) / hr**2 + (vv[2] - vv[0]) / (2 * hr) / rr[1]
    vt = (ex.at(z, [t + ht], rr)["vz_m_s"][0, 1] - ex.at(z, [t - ht], rr)["vz_m_s"][0, 1]) / (2 * ht)
    resid = rho * vt - mu * lap + dz_["pressure_pa"][0]
    assert abs(resid) < 1e-4 * abs(dz_["pressure_pa"][0])
    # flux is 2 pi int r v dr
    rq = np.linspace(0, R, 2001)
    vq = ex.at(z, [t], rq)["vz_m_s"][0]
    assert 2 * math.pi * np.trapezoid(rq * vq, rq) == pytest.approx(c["flow_m3_s"][0], rel=1e-5)


CASES = {
    # (parameters, duration, tolerance on eta/p/Q/vz), at the default numerics
    "long-elastic": (dict(viscosity_pa_s=3.5e-2), 12.0, 1e-3),
    "long-viscoelastic": (dict(viscosity_pa_s=3.5e-2, wall_viscosity_pa_s=1.0e3), 12.0, 1e-3),
}


@pytest.mark.parametrize("name", list(CASES))
def test_solver_started_from_rest_reaches_the_exact_periodic_solution(name):
    params, duration, tol = CASES[name]
    pr = _problem(**dict(params))
    ex = exact_for(pr)
    assert pr.vessel.length_m / ex.wavelength_m() < 0.1
    # from rest, as the test says (the default start is the periodic state since it exists)
    res, _ = run(pr, defaults(pr, duration, start="rest"))
    err = last_cycle_errors(res, ex, pr.inlet.period_s)
    for key in ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s", "vz"):
        assert err[key] < tol, (name, err)
    assert err["vr"] < 5 * tol, (name, err)


SHORT = {
    # short waves: a soft wall (E = 2e4 Pa) at 10 Hz puts three wavelengths in the tube
    "short-elastic": dict(viscosity_pa_s=0.1, young_modulus_pa=2.0e4, f_hz=10.0, a_in=400.0, a_out=200.0),
    "short-viscoelastic": dict(
        viscosity_pa_s=0.1, young_modulus_pa=2.0e4, wall_viscosity_pa_s=20.0, f_hz=10.0, a_in=400.0, a_out=200.0
    ),
}


@pytest.mark.parametrize("name", list(SHORT))
def test_the_periodic_state_with_short_waves_is_the_exact_one_to_the_grids_error(name):
    """The solver's periodic limit, where the waves are short: the discrete periodic state
    (``start = "periodic"``, the state a run from rest tends to; from rest the transient needs
    25 cycles here: 2.84e-3 (elastic) after 2.5 s against 2.74e-3 on the orbit) meets the exact
    one to 4e-3 on 512 x 33 cells, 2e-4 s; on a quarter of the cells it misses that bound by 3x
    (the tolerance is that of the grid: a refinement lowers it, see test_convergence). One
    period is run: started on the discrete periodic state, every cycle is that state's (the
    errors of the second cycle of a 0.2 s run equal the first's to 7 digits, measured)."""
    pr = _problem(**dict(SHORT[name]))
    ex = exact_for(pr)
    assert pr.vessel.length_m / ex.wavelength_m() > 3  # several wavelengths in the tube
    tol = 4e-3
    for nz, meets in ((512, True), (128, False)):
        res, _ = run(pr, replace(numerics(pr.inlet.period_s, nz, 33, 2e-4, out=1e-3), start="periodic"))
        err = last_cycle_errors(res, ex, pr.inlet.period_s)
        worst = max(err[key] for key in ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s", "vz"))
        assert (worst < tol) == meets and (err["vr"] < 5 * tol or not meets), (name, nz, err)


def test_latex_tube_with_water_from_rest_long_run():
    """Table 4.1's latex tube with water: the slowest transient (a mean flow decaying at
    nu j0^2/R^2 = 0.17 1/s) needs a long run, cheap at the default resolution. From rest (the
    default start is the periodic state, where there is no transient to wait for): the last
    cycle's largest error (v_z) is 1.0e-3 after 45 s, 1.5e-4 after 60 s, 7.8e-5 (the grid's)
    after 90 s (measured)."""
    pr = _problem()
    ex = exact_for(pr)
    res, _ = run(pr, defaults(pr, 60.0, start="rest"))
    err = last_cycle_errors(res, ex, 1.0)
    assert max(err["eta_mid_m"], err["pressure_mid_pa"], err["flow_mid_m3_s"], err["vz"]) < 1e-3, err


PHYSIOLOGICAL = {
    # a multi-harmonic aortic-like pressure (synthetic coefficients, 1.2 Hz, 8 harmonics)
    "latex-tube": (dict(), 1000.0),
    "aorta-viscoelastic": (
        dict(radius_m=0.008, length_m=0.15, wall_thickness_m=0.0014, young_modulus_pa=4e5, wall_viscosity_pa_s=5e3),
        1050.0,
    ),
    "femoral-fig-8-2": (
        dict(radius_m=0.008, length_m=0.13, wall_thickness_m=0.001, young_modulus_pa=1.3e6, wall_viscosity_pa_s=1e3),
        1050.0,
    ),
}
_IN = FourierPressure(
    1.2,
    0.0,
    (3000.0, -1500.0, 600.0, -300.0, 150.0, 80.0, 40.0, 20.0),
    (2500.0, 1000.0, -500.0, 250.0, -120.0, 60.0, -30.0, 15.0),
)
_OUT = FourierPressure(
    1.2,
    0.0,
    (2500.0, -1300.0, 500.0, -250.0, 120.0, 70.0, 30.0, 15.0),
    (2000.0, 900.0, -450.0, 200.0, -100.0, 50.0, -25.0, 12.0),
)


@pytest.mark.parametrize("name", list(PHYSIOLOGICAL))
def test_default_numerics_give_1e_3_for_physiological_inputs(name):
    vkw, rho = PHYSIOLOGICAL[name]
    pr = Problem(vessel(**vkw), fluid(density_kg_m3=rho), _IN, _OUT)
    ex = exact_for(pr)
    num = defaults(pr, 2 / 1.2)
    sim = Simulation(pr, num, ModelOptions(()))
    start_from_exact(sim, ex)
    err = last_cycle_errors(sim.run(), ex, 1 / 1.2)
    for key in ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s", "vz"):
        assert err[key] < 1e-3, (name, num, err)
    assert err["vr"] < 5e-3, (name, err)


def test_inviscid_fluid_gives_plug_flow():
    pr = Problem(vessel(wall_viscosity_pa_s=1e3), fluid(viscosity_pa_s=0.0), sine(4000.0), sine(2000.0))
    ex = exact_for(pr)
    sim = Simulation(pr, defaults(pr, 2.0), ModelOptions(()))
    start_from_exact(sim, ex)
    res = sim.run()
    assert np.ptp(res.vz_mid_m_s, axis=1).max() < 1e-12  # uniform in r
    err = last_cycle_errors(res, ex, 1.0)
    assert max(err["eta_mid_m"], err["flow_mid_m3_s"], err["vz"]) < 1e-3, err


def test_bessel_ratio_of_f10_equals_scipys_to_round_off():
    """F₁₀'s J₁/J₀ by its continued fraction (no scipy.special at startup) against jve."""
    from scipy.special import jve

    from pipeline.model.exact import _I32, bessel_j1_over_j0

    for alpha in np.logspace(-4, 3.5, 200):
        z = _I32 * alpha
        ref = jve(1, z) / jve(0, z)
        assert abs(bessel_j1_over_j0(z) - ref) <= 1e-14 * abs(ref), alpha


def test_womersley_factors_of_many_vessels_at_once_are_each_alone():
    """exact.womersley_f10_rows (a network's defaults: every vessel's factors in one Bessel
    recurrence) keeps for each array the very numbers womersley_f10_many gives it alone."""
    from pipeline.model import exact

    rng = np.random.default_rng(7)
    w = np.sort(rng.uniform(1.0, 400.0, 30))
    alphas = [R * np.sqrt(w * 1060.0 / 4e-3) for R in (0.002, 0.0086, 0.016)] + [np.zeros(3)]
    exact._F10.clear()
    alone = [exact.womersley_f10_many(a) for a in alphas]
    exact._F10.clear()
    exact.womersley_f10_rows(alphas)
    assert len(exact._F10) == len(alphas)
    for a, one in zip(alphas, alone, strict=True):
        assert exact.womersley_f10_many(a).tobytes() == one.tobytes()
    assert len(exact._F10) == len(alphas)  # all four answered from what the rows kept
