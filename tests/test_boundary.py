"""Boundary waveforms: evaluation, derivatives, validation of tables."""

import numpy as np
import pytest

from pipeline.model import FourierPressure, ParameterError, TablePressure


def test_fourier_series_values_and_derivative():
    w = FourierPressure(1.5, 100.0, (10.0, -3.0), (2.0,))
    t = np.linspace(0, 2, 101)
    om = 2 * np.pi * 1.5
    expected = 100 + 10 * np.cos(om * t) + 2 * np.sin(om * t) - 3 * np.cos(2 * om * t)
    assert np.allclose(w(t), expected, rtol=0, atol=1e-12)
    h = 1e-6
    assert np.allclose(w.derivative(t), (w(t + h) - w(t - h)) / (2 * h), rtol=1e-7, atol=1e-5)
    assert w.period_s == pytest.approx(1 / 1.5)
    assert w.max_frequency_hz() == pytest.approx(3.0)
    f, a = w.harmonics()
    assert f == 1.5 and a[0] == 100 and a[1] == 10 - 2j and a[2] == -3


def test_periodic_table_wraps_and_interpolates_without_overshoot():
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    p = np.array([0.0, 1.0, 0.0, -1.0, 0.0])
    w = TablePressure(t, p, periodic=True)
    assert w(1.25) == pytest.approx(1.0)
    assert w(-0.75) == pytest.approx(1.0)
    tt = np.linspace(0, 3, 3001)
    assert np.all(np.abs(w(tt)) <= 1.0 + 1e-12)  # PCHIP: no overshoot
    assert abs(w(0.999999) - w(1e-6)) < 1e-4  # continuous across the seam
    freq, amp = w.spectrum()
    assert freq[np.argmax(amp)] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "t,p,match",
    [
        ([0.0, 0.2, 0.1], [1, 2, 3], "row 3"),
        ([0.0, 0.1, 0.2], [1, float("nan"), 3], "row 2"),
        ([0.0], [1.0], "at least two rows"),
    ],
)
def test_bad_tables_are_refused(t, p, match):
    with pytest.raises(ParameterError, match=match):
        TablePressure(t, p, periodic=False, source="x.csv")


def test_non_periodic_table_must_cover_the_run():
    w = TablePressure([0.0, 1.0], [0.0, 1.0], periodic=False, source="x.csv")
    w.check_covers(1.0)
    with pytest.raises(ParameterError, match="duration"):
        w.check_covers(2.0)


@pytest.mark.parametrize("seed", range(4))
def test_the_tables_interpolant_is_scipys_pchip(seed):
    """boundary.Pchip (NumPy, so a table needs no SciPy import) is SciPy's PchipInterpolator:
    values and slopes at random points, for samples with extrema, flat runs and both end
    limiters, and for two samples."""
    from scipy.interpolate import PchipInterpolator

    from pipeline.model.boundary import Pchip

    rng = np.random.default_rng(seed)
    for n in (2, 3, 7, 40):
        x = np.cumsum(rng.uniform(0.1, 1.0, n))
        y = rng.normal(size=n)
        if n > 5:
            y[2:4] = y[2]  # a flat run
            y[-3:] = [0.0, 1.0, -5.0]  # an overshooting end slope, limited
        t = np.concatenate([rng.uniform(x[0], x[-1], 200), x])
        ref = PchipInterpolator(x, y, extrapolate=False)
        ours = Pchip(x, y)
        scale = np.abs(y).max()
        assert np.abs(ours(t) - ref(t)).max() <= 1e-13 * scale
        assert np.abs(ours.derivative(t) - ref.derivative()(t)).max() <= 1e-12 * scale / np.diff(x).min()
        assert np.isnan(ours(np.array([x[0] - 1.0, x[-1] + 1.0]))).all()


def test_a_table_samples_its_spectrum_once():
    """The spectrum is kept (a network asks for its inflow's once a vessel); what a caller does
    with the arrays it got does not change the next answer."""
    t = np.linspace(0.0, 1.0, 41)
    w = TablePressure(t, np.sin(2 * np.pi * t) + 0.3 * np.cos(6 * np.pi * t), periodic=True)
    f, a = w.spectrum()
    expected = a.copy()
    a[:] = 0.0
    f2, a2 = w.spectrum()
    assert np.array_equal(a2, expected) and np.array_equal(f2, f)
    assert np.array_equal(a2, TablePressure(t, w.pressure_pa, periodic=True).spectrum()[1])
    assert a2[np.argmax(a2)] == pytest.approx(1.0, rel=1e-3) and f2[np.argmax(a2)] == pytest.approx(1.0)
