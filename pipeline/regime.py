"""The expansion of section 5 judged against the free-boundary solution (4.17): errors of
a candidate run against a reference run of the same problem, their slopes in the amplitude
δ = max|η|/R, and where the δ-correction stops paying.

A *run* here is anything with ``time_s``, ``probes`` (the probe columns), ``r_mid_m`` and
``vz_mid_m_s`` (the mid-tube profiles on the physical radius) — a
:class:`~pipeline.model.SimulationResult` or a run folder's
:class:`~pipeline.runfolder.SimulatedRun` — and ``radius_m``.

Errors, all relative to the reference's largest magnitude over the run [-]:

``eta``, ``pressure``, ``flow``, ``axis_velocity``
    max over the run of |candidate − reference| of the mid-tube probe;
``profile``
    max over the run and over the common radii 0 ≤ r ≤ min(a_ref, a_cand) of the difference
    of the axial velocity profiles at mid-tube (each the interpolant of its spectral nodes),
    over the reference's largest axis velocity. The expansion's profile lives on 0 ≤ r ≤ R,
    the free-boundary one on 0 ≤ r ≤ R + η: only the common part is compared.
"""

from __future__ import annotations

import math

import numpy as np

from .model.radial import gll_points

__all__ = ["QUANTITIES", "expansion_error", "amplitude", "womersley", "slope", "crossover"]

#: quantity -> the mid-tube probe column it compares (profile: the velocity profile)
QUANTITIES = {
    "eta": "eta_mid_m",
    "pressure": "pressure_mid_pa",
    "flow": "flow_mid_m3_s",
    "axis_velocity": "vz_axis_mid_m_s",
    "profile": None,
}


def _radius(run) -> float:
    r = getattr(run, "radius_m", None)
    return float(r) if r is not None else float(run.problem.vessel.radius_m)


def amplitude(run) -> float:
    """δ = max |η_mid| / R over the run [-]."""
    return float(np.max(np.abs(run.probes["eta_mid_m"])) / _radius(run))


def womersley(radius_m: float, frequency_hz: float, density_kg_m3: float, viscosity_pa_s: float) -> float:
    """α = R √(2π f ρ/μ) [-]."""
    return radius_m * math.sqrt(2.0 * math.pi * frequency_hz * density_kg_m3 / viscosity_pa_s)


def _lagrange_rows(x_nodes: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Values of the Lagrange basis through ``x_nodes`` at the points ``xq`` (any shape),
    shape xq.shape + (n,): the barycentric formula, exact at the nodes."""
    diff = x_nodes[:, None] - x_nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / np.prod(diff, axis=1)
    d = xq[..., None] - x_nodes
    hit = np.abs(d) < 1e-14
    d = np.where(hit, 1.0, d)
    t = w / d
    phi = t / t.sum(axis=-1, keepdims=True)
    rows = hit.any(axis=-1)
    phi[rows] = hit[rows].astype(float)
    return phi


def _profile_error(ref, cand, n_points: int = 41) -> float:
    if ref.time_s.size != cand.time_s.size or not np.allclose(ref.time_s, cand.time_s):
        raise ValueError("the two runs must share their output times")
    nodes = []
    for run in (ref, cand):
        x = gll_points(run.r_mid_m.shape[1])
        if not np.allclose((run.r_mid_m / run.r_mid_m[:, -1:]) ** 2, x, atol=1e-10):
            raise ValueError('profile comparison needs the spectral radial basis (radial_basis = "spectral") for both')
        nodes.append(x)
    s = np.linspace(0.0, 1.0, n_points)
    a_ref, a_c = ref.r_mid_m[:, -1], cand.r_mid_m[:, -1]
    top = np.minimum(a_ref, a_c)[:, None] * s[None, :]  # the common radii at every time (nt, nq)
    # interpolants in x = (r/a)² of each profile (polynomials in x at the Gauss-Lobatto points)
    vr = np.einsum("tqn,tn->tq", _lagrange_rows(nodes[0], (top / a_ref[:, None]) ** 2), ref.vz_mid_m_s)
    vc = np.einsum("tqn,tn->tq", _lagrange_rows(nodes[1], (top / a_c[:, None]) ** 2), cand.vz_mid_m_s)
    scale = float(np.max(np.abs(ref.probes["vz_axis_mid_m_s"])))
    return float(np.max(np.abs(vr - vc))) / scale if scale > 0 else 0.0


def expansion_error(ref, cand, quantity: str, column: str | None = None) -> float:
    """Error of ``cand`` against ``ref`` in ``quantity`` (module docstring) [-]; ``column``
    names another probe column of the candidate to compare (e.g. its zeroth-order part
    ``eta00_mid_m``)."""
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity {quantity!r}: expected one of {sorted(QUANTITIES)}")
    if quantity == "profile":
        return _profile_error(ref, cand)
    col = QUANTITIES[quantity]
    x = np.asarray(cand.probes[column or col], dtype=float)
    y = np.asarray(ref.probes[col], dtype=float)
    if x.shape != y.shape:
        raise ValueError("the two runs must share their output times")
    scale = float(np.max(np.abs(y)))
    return float(np.max(np.abs(x - y)) / scale) if scale > 0 else 0.0


def slope(deltas, errors) -> float:
    """Least-squares slope of log(error) against log(δ): the order of the error in δ [-]."""
    d, e = np.asarray(deltas, dtype=float), np.asarray(errors, dtype=float)
    return float(np.polyfit(np.log(d), np.log(e), 1)[0])


def crossover(x, zeroth, corrected) -> float | None:
    """The first x at which the corrected error exceeds the zeroth order's, interpolated in
    log x on log(corrected/zeroth) between the two samples around it; None when the
    correction helps at every sample. ``x`` increasing (e.g. η α/R)."""
    x = np.asarray(x, dtype=float)
    ratio = np.log(np.asarray(corrected, dtype=float) / np.asarray(zeroth, dtype=float))
    above = np.nonzero(ratio > 0)[0]
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(x[0])
    lx = np.log(x[i - 1 : i + 1])
    t = -ratio[i - 1] / (ratio[i] - ratio[i - 1])
    return float(np.exp(lx[0] + t * (lx[1] - lx[0])))
