"""The solver's verification status, computed on the spot at a small size (seconds): errors
against the exact periodic solution and observed orders of convergence."""

from __future__ import annotations

import copy
import functools
import math

import numpy as np

from ..model import Fluid, FourierPressure, ModelOptions, Numerics, PeriodicSolution, Problem, Simulation, Vessel
from ..model.resolution import default_numerics

__all__ = ["verification_status"]

_LATEX = Vessel(0.011, 0.34, 0.0009, 1.0587e6)


def _exact_errors(wall_viscosity: float) -> dict[str, float | str]:
    v = Vessel(0.011, 0.34, 0.0009, 1.0587e6, wall_viscosity_pa_s=wall_viscosity)
    f = Fluid(1000.0, 3.5e-3)
    inlet, outlet = FourierPressure(1.0, 0.0, (0.0,), (4000.0,)), FourierPressure(1.0, 0.0, (0.0,), (2000.0,))
    pr = Problem(v, f, inlet, outlet)
    ex = PeriodicSolution(v, f, 1.0, inlet.harmonics()[1], outlet.harmonics()[1])
    sim = Simulation(pr, default_numerics(pr, 2.0), ModelOptions(()))
    eta = np.array([ex.at(z, [0.0])["eta_m"][0] for z in sim.axial.z])
    vz = np.stack([ex.at(z, [0.0], sim.radial.r)["vz_m_s"][0] for z in sim.axial.zc], axis=1)
    sim.set_state(eta, vz)
    res = sim.run()
    sel = res.time_s > 1.0 + 1e-9
    e = ex.at(0.17, res.time_s[sel], res.r_m)
    out: dict[str, float | str] = {}
    for col, key in (("eta_mid_m", "eta_m"), ("pressure_mid_pa", "pressure_pa"), ("flow_mid_m3_s", "flow_m3_s")):
        out[col] = float(np.abs(res.probes[col][sel] - e[key]).max() / np.abs(e[key]).max())
    out["vz_profile"] = float(np.abs(res.vz_mid_m_s[sel] - e["vz_m_s"]).max() / np.abs(e["vz_m_s"]).max())
    out["grid"] = f"{sim.numerics.axial_cells} x {sim.numerics.radial_nodes}, dt = {sim.numerics.time_step_s:.3g} s"
    return out


def _order(scheme: str, direction: str) -> float:
    def start(a):
        return FourierPressure(2.0, 1.5 * a, (-2.0 * a, 0.5 * a), ())

    v = Vessel(0.011, 0.34, 0.0009, 2e5)
    pr = Problem(v, Fluid(1000.0, 3.5e-3), start(1500.0), start(1000.0))
    if direction == "z":
        levels = [(n, 17, 1e-3) for n in (8, 16, 32)]
        h = [1 / 8, 1 / 16]
    elif direction == "r":
        levels = [(16, n, 1e-3) for n in (9, 17, 33)]
        h = [1 / 8, 1 / 16]
    else:
        base = 4e-3 if scheme == "second-order" else 1e-3
        levels = [(16, 17, base / k) for k in (1, 2, 4)]
        h = [base, base / 2]
    series = []
    for nz, nr, dt in levels:
        res = Simulation(pr, Numerics(0.5, nz, nr, dt, 4e-3, 0.5, 0.5), ModelOptions((), scheme)).run()
        series.append(np.concatenate([res.probes["eta_mid_m"] / 1e-4, res.probes["flow_mid_m3_s"] / 1e-5]))
    d = [float(np.abs(a - b).max()) for a, b in zip(series[:-1], series[1:], strict=True)]
    return math.log(d[0] / d[1]) / math.log(h[0] / h[1])


def verification_status() -> dict:
    """Exact-solution errors (latex tube, 1 Hz, default numerics) and observed orders.

    Computed once per process (a function of the code alone; about 10 s): `pipeline run`
    and `pipeline report` in one process, and the test suite, share it."""
    return copy.deepcopy(_verification_status())


@functools.cache
def _verification_status() -> dict:
    return {
        "exact_elastic": _exact_errors(0.0),
        "exact_viscoelastic": _exact_errors(1.0e3),
        "orders": {
            scheme: {d: _order(scheme, d) for d in ("z", "r", "t")} for scheme in ("second-order", "douglas-rachford")
        },
        "expected_orders": {"second-order": {"z": 2, "r": 2, "t": 2}, "douglas-rachford": {"z": 2, "r": 2, "t": 1}},
    }
