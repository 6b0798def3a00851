"""Observed orders of convergence in z, r and t for both schemes, from refinement studies.

Each study refines one direction (the others fixed) and fits the order from the differences
of successive levels, |u_h - u_{h/2}| ~ h^p, which cancels the errors of the fixed directions.
The problem (synthetic) has short enough waves and a thin enough boundary layer for every
direction to matter: E = 2e5 Pa (c = 3.3 m/s), f = 2 Hz (Womersley number 21), one cycle,
and a start p = A(1 - cos 2 pi f t)^2 whose first three derivatives vanish at t = 0, so that
the start from rest puts no weak singularity on the waves (a kink in d2p/dt2 would travel
with an elastic wave and spoil the max-norm orders).
"""

import numpy as np
import pytest
from helpers import fit_order, fluid, numerics, quiet_start, run, shared_array, vessel

from pipeline.model import Problem


def _problem(wall=0.0):
    v = vessel(young_modulus_pa=2e5, wall_viscosity_pa_s=wall)
    return Problem(v, fluid(), quiet_start(1500.0, 2.0), quiet_start(1000.0, 2.0))


def _series(res):
    i = np.searchsorted(res.time_s, 0.05)
    return np.concatenate(
        [
            res.probes["eta_mid_m"][i:] / 1e-4,
            res.probes["flow_mid_m3_s"][i:] / 1e-5,
            res.probes["vz_axis_mid_m_s"][i:] / 0.1,
        ]
    )


def _run_series(shared_once, scheme: str, wall: float, nz: int, nr: int, dt: float) -> np.ndarray:
    """:func:`_series` of one level, run once for the session: the finest level of the z and r
    studies (32 cells, 33 nodes, 1 ms) is also the finest of second-order's t study, so each
    scheme and wall would otherwise run it two or three times."""

    def make() -> np.ndarray:
        return _series(run(_problem(wall), numerics(0.5, nz, nr, dt, out=4e-3), scheme=scheme)[0])

    return shared_array(shared_once, f"convergence-{scheme}-{wall!r}-{nz}-{nr}-{dt!r}", make)


STUDIES = {
    # direction: (levels, builder(level) -> (nz, nr, dt)); three levels (two differences) fit
    # within 0.03 of the expected order in every study but Douglas-Rachford's t (measured,
    # second-order / Douglas-Rachford, no wall viscosity and 1e3 Pa s: z 2.006 2.001 / 2.011
    # 2.001, r 2.029 1.981 / 2.028 1.981, t 1.999 2.001); a fourth, finer level (64 cells, 65
    # nodes, 0.5 ms) moved them by at most 0.02 (to 2.004 2.001 / 2.006 2.001, 2.012 1.989 /
    # 2.011 1.989, 2.000 2.001)
    "z": ([8, 16, 32], lambda n: (n, 33, 1e-3)),
    "r": ([9, 17, 33], lambda n: (32, n, 1e-3)),
    "t": ([4e-3, 2e-3, 1e-3], lambda dt: (32, 33, dt)),
}
EXPECTED = {("second-order", "t"): 2.0, ("douglas-rachford", "t"): 1.0}


@pytest.mark.parametrize("scheme", ["second-order", "douglas-rachford"])
@pytest.mark.parametrize("direction", ["z", "r", "t"])
@pytest.mark.parametrize("wall", [0.0, 1.0e3])
def test_observed_order(scheme, direction, wall, shared_once):
    levels, build = STUDIES[direction]
    if (scheme, direction) == ("douglas-rachford", "t"):
        # first order is asymptotic only below ~1 ms here; three levels (1 to 0.25 ms) fit
        # 0.929 (no wall viscosity) and 0.991 (1e3 Pa s), the fourth (0.125 ms, half the cost)
        # would make them 0.946 and 0.993
        levels = [lv / 4 for lv in levels]
    out = [_run_series(shared_once, scheme, wall, *build(lv)) for lv in levels]
    diffs = [float(np.max(np.abs(a - b))) for a, b in zip(out[:-1], out[1:], strict=True)]
    h = [1.0 / lv if direction != "t" else lv for lv in levels[:-1]]
    if direction == "r":
        h = [1.0 / (lv - 1) for lv in levels[:-1]]
    order = fit_order(h, diffs)
    expected = EXPECTED.get((scheme, direction), 2.0)
    assert abs(order - expected) < 0.25, (scheme, direction, wall, order, diffs)
