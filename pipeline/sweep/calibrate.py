"""Calibration by simulation, on the sweep executors: find the wall parameter for which a
simulated metric equals its measured (or reported) reference, by least squares over a set of
simulations run in parallel.

For one parameter θ and one metric m(θ) with reference m*, the simulations at θ_1..θ_n give
the residuals r_i = m(θ_i) − m*; a quadratic least-squares fit r(θ) ≈ a + bθ + cθ² is solved
for r = 0 nearest to the centre, its uncertainty propagated from the reference's
uncertainty σ* as σ_θ = σ* / |r'(θ̂)|, and the fit's RMS is the residual reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PipelineError
from .executors import check_options, executor, probe_scheduler
from .tasks import run_point

__all__ = ["SimulatedFit", "calibrate_by_simulation"]


@dataclass(frozen=True)
class SimulatedFit:
    parameter: str
    value: float
    sigma: float
    residual_rms: float
    samples: tuple[tuple[float, float], ...]  # (θ, m(θ))


def calibrate_by_simulation(
    base: str,
    kind: str,
    parameter: str,
    metric: str,
    target: float,
    target_sigma: float,
    lo: float,
    hi: float,
    n: int = 7,
    scheduler: str | None = None,
    workers: int | None = None,
) -> SimulatedFit:
    """Fit ``parameter`` in [lo, hi] so that ``metric`` equals ``target``."""
    thetas = np.linspace(lo, hi, n)
    check_options(scheduler, workers)
    if scheduler is not None and scheduler.startswith("tcp://"):
        probe_scheduler(scheduler)
    with executor(scheduler, workers) as (ex, _):
        futures = [ex.submit(run_point, base, kind, {parameter: float(t)}) for t in thetas]
        recs = [f.result() for f in futures]
    bad = [r for r in recs if r["status"] != "ok"]
    if bad:
        raise PipelineError(f"calibration: a simulation failed: {bad[0]['error']}")
    m = np.array([r["metrics"][metric] for r in recs])
    x = (thetas - thetas.mean()) / (hi - lo)
    coef = np.polyfit(x, m - target, 2)
    roots = [z.real for z in np.roots(coef) if abs(z.imag) < 1e-12]
    if not roots:
        raise PipelineError(f"calibration: {metric} does not reach {target} for {parameter} in [{lo}, {hi}]")
    z = min(roots, key=abs)
    slope = (2 * coef[0] * z + coef[1]) / (hi - lo)
    value = float(thetas.mean() + z * (hi - lo))
    rms = float(np.sqrt(np.mean((np.polyval(coef, x) - (m - target)) ** 2)))
    sigma = float(target_sigma / abs(slope)) if slope != 0 else math.inf
    return SimulatedFit(parameter, value, sigma, rms, tuple(zip(thetas.tolist(), m.tolist(), strict=True)))
