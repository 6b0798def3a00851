"""Sobol sensitivity indices from a sampled sweep, through a polynomial-chaos surrogate.

The sample of a sweep is not a Saltelli design, so the indices are computed the documented
alternative way (Sudret 2008): fit, by least squares, an expansion in orthonormal Legendre
polynomials of total degree ≤ 2 in the parameters mapped to [−1, 1]; the variance splits over
its terms, so

    S_i  = Σ_{terms in x_i only} c² / Σ_{all non-constant terms} c²   (first order)
    ST_i = Σ_{terms containing x_i} c² / Σ_{all non-constant terms} c²  (total)

exact for any model that is a polynomial of degree ≤ 2 in uniform parameters, and a good
estimate for smooth ones (the fit's R² is returned to judge that).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

__all__ = ["sobol_indices"]


def _legendre(k: int, x: np.ndarray) -> np.ndarray:
    # orthonormal on [-1, 1] with the uniform density 1/2
    if k == 0:
        return np.ones_like(x)
    if k == 1:
        return math.sqrt(3.0) * x
    return math.sqrt(5.0) * 0.5 * (3.0 * x * x - 1.0)


def sobol_indices(x: np.ndarray, y: np.ndarray, ranges: list[tuple[float, float]], degree: int = 2) -> dict:
    """First-order and total indices of ``y`` for the columns of ``x`` (uniform on ``ranges``).

    Returns
    -------
    dict
        ``first`` and ``total`` (lists, one per parameter) and ``r2`` of the surrogate.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    d = x.shape[1]
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    u = 2.0 * (x - lo) / (hi - lo) - 1.0
    terms = [a for a in itertools.product(range(degree + 1), repeat=d) if sum(a) <= degree]
    basis = np.column_stack([np.prod([_legendre(k, u[:, j]) for j, k in enumerate(a)], axis=0) for a in terms])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    resid = y - basis @ coef
    var_y = float(np.var(y))
    r2 = 1.0 - float(np.mean(resid**2)) / var_y if var_y > 0 else 1.0
    var = sum(c * c for a, c in zip(terms, coef, strict=True) if any(a))
    first, total = [], []
    for i in range(d):
        s = sum(c * c for a, c in zip(terms, coef, strict=True) if a[i] > 0 and sum(a) == a[i])
        t = sum(c * c for a, c in zip(terms, coef, strict=True) if a[i] > 0)
        first.append(s / var if var > 0 else 0.0)
        total.append(t / var if var > 0 else 0.0)
    return {"first": first, "total": total, "r2": r2}
