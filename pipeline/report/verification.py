"""The solver's verification status, computed on the spot at a small size (seconds): errors
against the exact periodic solution and observed orders of convergence.

The status is a function of the model's code and of numpy/scipy alone, so it is kept in a
cache keyed by a hash of those (``$PIPELINE_CACHE_DIR``, else ``$XDG_CACHE_HOME`` or
``~/.cache``, under ``arterial-fsi-pipeline/``): a `pipeline run` or `pipeline report`
recomputes it only after the model changed. A cache that cannot be read or written is
ignored (recomputed, not an error)."""

from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import json
import math
import os
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no lock, each process computes its own
    fcntl = None  # type: ignore[assignment]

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


def verification_status(cached: bool = True) -> dict:
    """Exact-solution errors (latex tube, 1 Hz, default numerics) and observed orders.

    Parameters
    ----------
    cached : bool
        Use the status computed before for the same model code (in this process, else in the
        cache folder; about 10 s to compute). ``False`` computes it afresh.
    """
    if not cached:
        return compute_status()
    return copy.deepcopy(_verification_status())


def code_key() -> str:
    """sha256 of the model's sources, this module's and the numpy/scipy versions: the inputs
    the verification status is a function of."""
    import scipy

    h = hashlib.sha256(f"numpy {np.__version__} scipy {scipy.__version__}\n".encode())
    model = Path(__file__).resolve().parent.parent / "model"
    for path in sorted(model.glob("*.py")) + [Path(__file__).resolve()]:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def cache_file(key: str | None = None) -> Path:
    """Where the status of this code (``key``: :func:`code_key`) is kept (see the module's docstring)."""
    base = os.environ.get("PIPELINE_CACHE_DIR")
    if not base:
        base = str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "arterial-fsi-pipeline")
    return Path(base) / f"verification-{(key or code_key())[:32]}.json"


def _cached(path: Path, key: str) -> dict | None:
    try:
        doc = json.loads(path.read_text())
        if isinstance(doc, dict) and doc.get("key") == key and isinstance(doc.get("status"), dict):
            return doc["status"]
    except (OSError, ValueError):
        pass  # no cache yet, or not readable
    return None


@functools.cache
def _verification_status() -> dict:
    key = code_key()  # reads every model source once
    path = cache_file(key)
    status = _cached(path, key)
    if status is not None:
        return status
    with contextlib.ExitStack() as stack:
        try:  # processes that start together compute it once: the others wait and read it
            path.parent.mkdir(parents=True, exist_ok=True)
            lock = stack.enter_context(open(path.with_name(path.name + ".lock"), "w"))
            if fcntl is not None:
                fcntl.flock(lock, fcntl.LOCK_EX)
        except OSError:
            pass  # no lock where the cache folder cannot be written: each computes its own
        status = _cached(path, key)
        if status is not None:
            return status
        status = compute_status()
        _store(path, key, status)
    return status


def _store(path: Path, key: str, status: dict) -> None:
    try:  # a cache: written whole by a rename, and nothing lost if it cannot be
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"key": key, "status": status}, indent=1))
        os.replace(tmp, path)
    except OSError:
        pass


def compute_status() -> dict:
    """The status computed afresh (no cache)."""
    return {
        "exact_elastic": _exact_errors(0.0),
        "exact_viscoelastic": _exact_errors(1.0e3),
        "orders": {
            scheme: {d: _order(scheme, d) for d in ("z", "r", "t")} for scheme in ("second-order", "douglas-rachford")
        },
        "expected_orders": {"second-order": {"z": 2, "r": 2, "t": 2}, "douglas-rachford": {"z": 2, "r": 2, "t": 1}},
    }
