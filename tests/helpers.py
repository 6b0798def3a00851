"""Shared builders for the tests. Every parameter set here is synthetic unless it says it is
Table 4.1's (Canic et al. 2006); none of it is a measurement."""

from __future__ import annotations

import contextlib
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pipeline.model import Fluid, FourierPressure, ModelOptions, Numerics, PeriodicSolution, Problem, Simulation, Vessel
from pipeline.model.resolution import default_numerics

#: Table 4.1, latex tube column (sigma = 0.5, p_ref = 0 assumed)
LATEX = dict(radius_m=0.011, length_m=0.34, wall_thickness_m=0.0009, young_modulus_pa=1.0587e6)
WATER = dict(density_kg_m3=1000.0, viscosity_pa_s=3.5e-3)


def vessel(**kw) -> Vessel:
    return Vessel(**{**LATEX, **kw})


def fluid(**kw) -> Fluid:
    return Fluid(**{**WATER, **kw})


def sine(amp_pa: float, f_hz: float = 1.0) -> FourierPressure:
    """A sin(2 pi f t): zero at t = 0, so a start from rest is compatible."""
    return FourierPressure(f_hz, 0.0, (0.0,), (amp_pa,))


def smooth_start(amp_pa: float, f_hz: float = 1.0) -> FourierPressure:
    """A (1 - cos 2 pi f t): value and slope zero at t = 0 (clean convergence studies)."""
    return FourierPressure(f_hz, amp_pa, (-amp_pa,), ())


def quiet_start(amp_pa: float, f_hz: float = 1.0) -> FourierPressure:
    """A (1 - cos 2 pi f t)^2 = A (3/2 - 2 cos + cos(2.)/2): its first three derivatives vanish
    at t = 0, so a start from rest sends no weak singularity along the waves."""
    return FourierPressure(f_hz, 1.5 * amp_pa, (-2.0 * amp_pa, 0.5 * amp_pa), ())


def numerics(duration_s, nz, nr, dt, out=None, fields=None) -> Numerics:
    out = out or dt
    return Numerics(duration_s, nz, nr, dt, out, fields or duration_s, duration_s)


def run(problem: Problem, num: Numerics, corrections=(), scheme="second-order", **opt):
    sim = Simulation(problem, num, ModelOptions(tuple(corrections), scheme, **opt))
    return sim.run(), sim


def exact_for(problem: Problem) -> PeriodicSolution:
    f, a = problem.inlet.harmonics()
    _, b = problem.outlet.harmonics()
    return PeriodicSolution(problem.vessel, problem.fluid, f, a, b)


def start_from_exact(sim: Simulation, ex: PeriodicSolution) -> None:
    """Initial state = the exact periodic state at t = 0, interpolated on the grid."""
    eta = np.array([ex.at(z, [0.0])["eta_m"][0] for z in sim.axial.z])
    vz = np.stack([ex.at(z, [0.0], sim.radial.r)["vz_m_s"][0] for z in sim.axial.zc], axis=1)
    sim.set_state(eta, vz)


def last_cycle_errors(res, ex: PeriodicSolution, period_s: float) -> dict[str, float]:
    """Max error over the last cycle at mid-tube, relative to the max of the exact signal."""
    t = res.time_s
    sel = t >= t[-1] - period_s - 1e-9
    e = ex.at(res.problem.vessel.length_m / 2, t[sel], res.r_m)
    out = {}
    for col, key in (("eta_mid_m", "eta_m"), ("pressure_mid_pa", "pressure_pa"), ("flow_mid_m3_s", "flow_m3_s")):
        out[col] = float(np.abs(res.probes[col][sel] - e[key]).max() / np.abs(e[key]).max())
    out["vz"] = float(np.abs(res.vz_mid_m_s[sel] - e["vz_m_s"]).max() / np.abs(e["vz_m_s"]).max())
    out["vr"] = float(np.abs(res.vr_mid_m_s[sel] - e["vr_m_s"]).max() / np.abs(e["vr_m_s"]).max())
    return out


def defaults(problem: Problem, duration_s: float, scheme="second-order", **given) -> Numerics:
    return default_numerics(problem, duration_s, scheme, **given)


def fit_order(h, err) -> float:
    """Slope of log(err) against log(h): the observed order of convergence."""
    return float(np.polyfit(np.log(np.asarray(h, float)), np.log(np.asarray(err, float)), 1)[0])


@contextlib.contextmanager
def small_disk(where: Path, size: str) -> Iterator[Path]:
    """A filesystem of ``size`` (a tmpfs, e.g. "400k", "16m") mounted at ``where``, unmounted
    after; the test is skipped where mounting is not allowed (not root, a container without
    the capability)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a filesystem needs root")
    where.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode().strip()})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)
