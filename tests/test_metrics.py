"""Metrics against signals with known answers, and the paper's claim of §5 by the loop method."""

import math

import numpy as np
import pytest
from helpers import defaults, exact_for, fluid, sine, start_from_exact, vessel

from pipeline import metrics as m
from pipeline.model import ModelOptions, Problem, Simulation

T = np.linspace(0.0, 1.0, 1000, endpoint=False)  # one period, uniform


def test_error_norms_of_known_differences():
    ref = np.sin(2 * math.pi * T) + 2.0
    x = ref + 0.1
    assert m.max_error(x, ref) == pytest.approx(0.1)
    assert m.rms_error(x, ref) == pytest.approx(0.1)
    assert m.relative_l2(x, ref) == pytest.approx(0.1 / math.sqrt(np.mean(ref**2)))
    with pytest.raises(ValueError):
        m.max_error(x[:-1], ref)


@pytest.mark.parametrize("lag", [0.0, 0.0123, -0.05, 0.2])
def test_phase_lag_of_two_sinusoids(lag):
    ref = np.sin(2 * math.pi * T) + 0.3 * np.sin(4 * math.pi * T)
    x = 1.7 * (np.sin(2 * math.pi * (T - lag)) + 0.3 * np.sin(4 * math.pi * (T - lag))) + 5.0
    assert m.phase_lag_s(T, x, ref) == pytest.approx(lag, abs=2e-5)


def test_peak_error():
    ref = np.exp(-(((T - 0.3) / 0.05) ** 2))
    x = 1.1 * np.exp(-(((T - 0.35) / 0.05) ** 2))
    dv, dt = m.peak_error(T, x, ref)
    assert dv == pytest.approx(0.1, abs=1e-6) and dt == pytest.approx(0.05, abs=1e-3)


def test_loop_area_of_an_ellipse():
    a, b = 3.0, 0.5
    x, y = a * np.cos(2 * math.pi * T), b * np.sin(2 * math.pi * T)
    assert m.loop_area(x, y) == pytest.approx(math.pi * a * b, rel=1e-5)
    assert m.loop_area(x, 2 * x) == pytest.approx(0.0, abs=1e-12)  # a line has no area


def test_armentano_moduli_of_a_kelvin_voigt_loop():
    e_d, eta_d, w = 2.0e7, 3.0e4, 2 * math.pi * 1.2
    t = np.linspace(0, 1 / 1.2, 2000, endpoint=False)
    d = 0.02 + 5e-4 * np.sin(w * t) + 1e-4 * np.cos(2 * w * t)
    p = 1.2e4 + e_d * (d - d.mean()) + eta_d * (5e-4 * w * np.cos(w * t) - 2e-4 * w * np.sin(2 * w * t))
    fit = m.armentano_moduli(t, d, p)
    assert fit["elastic_pa_m"] == pytest.approx(e_d, rel=1e-5)
    assert fit["viscous_pa_s_m"] == pytest.approx(eta_d, rel=1e-4)
    # the loop area is the work of the viscous term: eta_D (T/2) sum_n (n w |D_n|)^2
    area = m.loop_area(d, p)
    assert area == pytest.approx(eta_d * 0.5 / 1.2 * w**2 * (5e-4**2 + 4 * 1e-4**2), rel=1e-3)


def test_fluid_viscosity_does_not_change_the_hysteresis_loop_to_leading_order():
    """§5: the fluid's viscosity brings a memory effect but, to leading order, the
    pressure-diameter loop's viscous modulus is the wall's alone. Elastic-like latex tube
    with hC_v/R = 1e3 Pa s, mu = 0 against mu = 3.5e-3 Pa s, both started from their exact
    periodic states; the loop fit returns D0/2 in both."""
    fits = {}
    for mu in (0.0, 3.5e-3):
        pr = Problem(vessel(wall_viscosity_pa_s=1e3), fluid(viscosity_pa_s=mu), sine(4000.0), sine(2000.0))
        sim = Simulation(pr, defaults(pr, 2.0, output_interval_s=1e-3), ModelOptions(()))
        start_from_exact(sim, exact_for(pr))
        res = sim.run()
        last = res.time_s > 1.0 + 1e-9
        fits[mu] = m.armentano_moduli(
            res.time_s[last], res.probes["diameter_mid_m"][last], res.probes["pressure_mid_pa"][last]
        )
        d0 = pr.vessel.damping_pa_s_m
        assert fits[mu]["viscous_pa_s_m"] == pytest.approx(d0 / 2, rel=2e-3)
        assert fits[mu]["elastic_pa_m"] == pytest.approx(pr.vessel.stiffness_pa_m / 2, rel=2e-3)
    assert fits[0.0]["viscous_pa_s_m"] == pytest.approx(fits[3.5e-3]["viscous_pa_s_m"], rel=2e-3)


def test_range_normalised_errors_see_the_pulsation_not_the_mean():
    """The issue's case: a rigid tube (a constant diameter) against a diameter pulsating by
    2.3 % of its mean. The relative L2 error is ~0.8 % (its mean dominates); over the
    peak-to-peak range the RMS error is 1/(2 sqrt 2) exactly and the amplitude error -1."""
    from pipeline.metrics import amplitude_error, mean_error, range_rms_error, relative_l2

    t = np.arange(200) / 200.0
    d0, half = 6.25e-3, 0.0115 * 6.25e-3
    ref = d0 + half * np.sin(2 * np.pi * t)
    rigid = np.full_like(ref, d0)
    assert relative_l2(rigid, ref) < 0.009
    assert range_rms_error(rigid, ref) == pytest.approx(1 / (2 * np.sqrt(2)), rel=1e-12)
    assert amplitude_error(rigid, ref) == pytest.approx(-1.0, abs=1e-12)
    assert mean_error(rigid, ref) == pytest.approx(0.0, abs=1e-12)
    # a model with the right pulsation 10 % too large and offset by a tenth of the range
    model = d0 + 0.1 * 2 * half + 1.1 * half * np.sin(2 * np.pi * t)
    assert amplitude_error(model, ref) == pytest.approx(0.1, rel=1e-9)
    assert mean_error(model, ref) == pytest.approx(0.1, rel=1e-9)
    with pytest.raises(ValueError, match="no range"):
        range_rms_error(ref, rigid)
