"""Small linear algebra of the model: symmetric tridiagonal matrices (factored once by
LAPACK), small dense symmetric ones (inverted once) and a tridiagonal solver vectorised over
leading axes (complex allowed). The radial and axial discretisations, the time schemes and
the periodic solve all use them; they know nothing of the model.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["SymTridiagonal", "TridiagonalSPD", "DenseSymmetric", "DenseSPD", "thomas"]


class SymTridiagonal:
    """A symmetric tridiagonal matrix given by its diagonal (n) and off-diagonal (n−1)."""

    def __init__(self, diag: np.ndarray, off: np.ndarray) -> None:
        self.diag = np.asarray(diag, dtype=float).copy()
        self.off = np.asarray(off, dtype=float).copy()
        self._tiled: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _tiles(self, columns: int) -> tuple[np.ndarray, np.ndarray]:
        """Diagonal and coupling of consecutive entries of the Fortran-flattened columns
        (zero across column boundaries), cached per number of columns."""
        if columns not in self._tiled:
            n = self.diag.size
            link = np.zeros(n)
            link[: n - 1] = self.off
            self._tiled[columns] = (np.tile(self.diag, columns), np.tile(link, columns)[:-1])
        return self._tiled[columns]

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """A x for a vector or the columns of a matrix (rows = unknowns).

        Columns in Fortran order are treated as one long vector with the couplings across
        column boundaries set to zero: three passes over contiguous memory instead of
        strided ones (this is the inner loop of every radial step).
        """
        if x.ndim == 2 and x.flags.f_contiguous and not x.flags.c_contiguous and out is None:
            d, link = self._tiles(x.shape[1])
            flat = x.ravel(order="F")
            y = d * flat
            t = link * flat[:-1]
            y[1:] += t
            np.multiply(link, flat[1:], out=t)
            y[:-1] += t
            return y.reshape(x.shape, order="F")
        d = self.diag if x.ndim == 1 else self.diag[:, None]
        e = self.off if x.ndim == 1 else self.off[:, None]
        y = np.multiply(d, x, out=out)
        y[1:] += e * x[:-1]
        y[:-1] += e * x[1:]
        return y


class TridiagonalSPD(SymTridiagonal):
    """A symmetric positive definite tridiagonal matrix, factored once (LAPACK ``pttrf``)."""

    def __init__(self, diag: np.ndarray, off: np.ndarray) -> None:
        super().__init__(diag, off)
        if self.diag.size == 1:  # LAPACK's wrappers refuse an empty off-diagonal
            if not self.diag[0] > 0:
                raise np.linalg.LinAlgError("tridiagonal matrix not positive definite (its one entry)")
            self._d, self._e = self.diag, self.off
            return
        d, e, info = lapack.dpttrf(self.diag, self.off)
        if info != 0:
            raise np.linalg.LinAlgError(f"tridiagonal matrix not positive definite (pttrf info {info})")
        self._d, self._e = d, e

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for one or many right-hand sides (columns of b)."""
        if self._d.size == 1:
            return np.asarray(b, dtype=float) / self._d[0]
        x, info = lapack.dpttrs(self._d, self._e, b)
        if info != 0:  # pragma: no cover - only on malformed input
            raise np.linalg.LinAlgError(f"pttrs info {info}")
        return x


class DenseSymmetric:
    """A small dense symmetric matrix with the product interface of :class:`SymTridiagonal`."""

    def __init__(self, matrix: np.ndarray) -> None:
        self.matrix = np.asarray(matrix, dtype=float)

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """A x for a vector or the columns of a matrix (rows = unknowns)."""
        return np.matmul(self.matrix, x, out=out)


class DenseSPD(DenseSymmetric):
    """A small dense SPD matrix, inverted once (n is a few tens: a solve is one product)."""

    def __init__(self, matrix: np.ndarray) -> None:
        super().__init__(matrix)
        np.linalg.cholesky(self.matrix)  # raises LinAlgError if not positive definite
        self._inv = np.linalg.inv(self.matrix)
        self._inv = 0.5 * (self._inv + self._inv.T)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for one or many right-hand sides (columns of b)."""
        return self._inv @ b


def thomas(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve tridiagonal systems, vectorised over leading axes.

    Parameters
    ----------
    lower, diag, upper : ndarray (..., n−1), (..., n), (..., n−1)
        Sub-, main and super-diagonal (complex allowed).
    rhs : ndarray (..., n) or (..., n, m)
        Right-hand sides (columns: several per system).
    """
    n = diag.shape[-1]
    extra = rhs.ndim - diag.ndim
    d = diag.astype(complex).copy()
    b = rhs.astype(complex).copy()

    def col(a):
        return a[(...,) + (None,) * extra]

    for i in range(1, n):
        w = lower[..., i - 1] / d[..., i - 1]
        d[..., i] -= w * upper[..., i - 1]
        if extra:
            b[..., i, :] -= col(w) * b[..., i - 1, :]
        else:
            b[..., i] -= w * b[..., i - 1]
    x = np.empty_like(b)
    if extra:
        x[..., n - 1, :] = b[..., n - 1, :] / col(d[..., n - 1])
        for i in range(n - 2, -1, -1):
            x[..., i, :] = (b[..., i, :] - col(upper[..., i]) * x[..., i + 1, :]) / col(d[..., i])
    else:
        x[..., n - 1] = b[..., n - 1] / d[..., n - 1]
        for i in range(n - 2, -1, -1):
            x[..., i] = (b[..., i] - upper[..., i] * x[..., i + 1]) / d[..., i]
    return x
