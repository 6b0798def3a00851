"""Shared builders for the tests. Every parameter set here is synthetic unless it says it is
Table 4.1's (Canic et al. 2006); none of it is a measurement."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import math
import os
import subprocess
import textwrap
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


def shared_array(shared_once, name: str, make) -> np.ndarray:
    """The array ``make()`` computed once for the session, by the first pytest-xdist worker that
    asks (``shared_once``, tests/conftest.py): a refinement study's level that several studies
    share is run once."""

    def write(folder: Path) -> None:
        np.save(folder / "array.npy", make())

    return np.load(shared_once(name, write) / "array.npy")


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


#: a small synthetic tube (the latex tube's wall, driven by two pressure ends): the bad-input
#: corpus' simulation and, with a reference pressure, the user folder's
SMALL_TUBE = textwrap.dedent("""
    [vessel]
    radius_m = 0.011
    length_m = 0.34
    wall_thickness_m = 0.0009
    young_modulus_pa = 1.0587e6
    wall_viscosity_pa_s = 1000.0
    [inlet]
    kind = "fourier"
    frequency_hz = 1.0
    mean_pa = 2000.0
    cos_pa = [-2000.0]
    [outlet]
    kind = "fourier"
    frequency_hz = 1.0
    mean_pa = 1000.0
    cos_pa = [-1000.0]
    [model]
    corrections = []
    [numerics]
    duration_s = 2.0
    axial_elements = 8
    radial_nodes = 8
    time_step_s = 0.01
""")
#: the small tube of a user's own, with a reference pressure (the catheter's series is gauge)
USER_SIM = SMALL_TUBE.replace(
    "wall_viscosity_pa_s = 1000.0", "wall_viscosity_pa_s = 1000.0\nreference_pressure_pa = 10654.7"
)


_SERIES = 'dataset = "my-catheter", file = "cath.csv", series_column = "pressure_mid_pa", '


def user_experiment(name: str, metric: str = "range_rms") -> str:
    return textwrap.dedent(f"""
        [experiment]
        title = "{name}: a user's bench"
        question = "is my catheter's pressure the model's?"
        paper = "none"
        datasets = ["my-catheter"]
        periodic_tolerance = 1e-6

        [[simulations]]
        label = "tube"
        config = "simulations/tube.toml"

        [[metrics]]
        id = "pressure_shape"
        description = "RMS error of the mid-tube pressure over its pulsatile range"
        role = "consistency"
        extract = "series_error"
        simulation = "tube"
        args = {{ column = "pressure_mid_pa", {_SERIES}metric = "{metric}" }}
        compare = "none"
        """)


def user_project(proj: Path) -> Path:
    """A user's folder ``proj`` with experiments/ (bench-a, bench-b: one small tube each) and
    datasets/ (my-catheter) of its own, outside the checkout (synthetic numbers, marked so)."""
    (proj / "experiments" / "simulations").mkdir(parents=True)
    (proj / "experiments" / "simulations" / "tube.toml").write_text(USER_SIM)
    (proj / "experiments" / "bench-a.toml").write_text(user_experiment("bench-a"))
    (proj / "experiments" / "bench-b.toml").write_text(user_experiment("bench-b", "amplitude"))
    ds = proj / "datasets" / "my-catheter"
    ds.mkdir(parents=True)
    rows = ["# SYNTHETIC (a test): not a measurement", "time_s,p_mmhg"]
    rows += [f"{i / 20},{80 + 15 * (1 - math.cos(2 * math.pi * i / 20)):.6f}" for i in range(20)]
    (ds / "cath.csv").write_text("\n".join(rows) + "\n")
    sha = hashlib.sha256((ds / "cath.csv").read_bytes()).hexdigest()
    (ds / "manifest.toml").write_text(
        textwrap.dedent(f"""
        [dataset]
        name = "my-catheter"
        citation = "none: synthetic numbers of the test suite"
        description = "a synthetic catheter pressure (gauge), for the tests"

        [[files]]
        path = "cath.csv"
        sha256 = "{sha}"

        [files.columns.time_s]
        quantity = "time"
        kind = "reconstructed"
        recipe = "synthetic"
        source = "tests/helpers.py"

        [files.columns.p_mmhg]
        quantity = "mid-tube pressure against atmosphere"
        kind = "reconstructed"
        recipe = "synthetic"
        source = "tests/helpers.py"
        canonical = "pressure_mid_pa"
        datum = "gauge"
        """)
    )
    return proj


def _arrays(obj, key="", out=None) -> dict:
    """Every array and number of a result (dataclass, dicts, lists), by path."""
    out = {} if out is None else out
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            if f.name not in ("wall_time_s", "problem", "numerics", "options", "segment"):
                _arrays(getattr(obj, f.name), f"{key}.{f.name}", out)
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _arrays(v, f"{key}.{k}", out)
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _arrays(v, f"{key}[{i}]", out)
    elif isinstance(obj, (np.ndarray, float, int, str, bool)) or obj is None:
        out[key] = obj
    return out


def assert_identical(a, b) -> None:
    """Two runs' results equal in every array and number (NaN where NaN)."""
    xa, xb = _arrays(a), _arrays(b)
    assert xa.keys() == xb.keys()
    for k, v in xa.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, xb[k], equal_nan=v.dtype.kind == "f"), k
        elif isinstance(v, float) and np.isnan(v):
            assert np.isnan(xb[k]), k
        else:
            assert v == xb[k], k

