"""Small linear algebra of the model: symmetric tridiagonal matrices (factored once by
LAPACK), small dense symmetric ones (inverted once) and a tridiagonal solver vectorised over
leading axes (complex allowed). The radial and axial discretisations, the time schemes and
the periodic solve all use them; they know nothing of the model.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["SymTridiagonal", "TridiagonalSPD", "DenseSymmetric", "DenseSPD", "thomas", "TreeSolver"]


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


class TreeSolver:
    """Symmetric systems whose graph is a tree (a network's pressure unknowns: a chain per
    vessel, joined at junctions), solved by elimination from the leaves to the root — no
    fill, cost linear in the unknowns — for many systems of the same tree at once.

    Parameters
    ----------
    parent : ndarray of int (n,)
        Every unknown's neighbour towards the root (−1 for the root).
    """

    def __init__(self, parent: np.ndarray) -> None:
        parent = np.asarray(parent, dtype=int)
        n = parent.size
        depth = np.full(n, -1)
        roots = np.nonzero(parent < 0)[0]
        if roots.size != 1:
            raise ValueError("a tree has one root")
        depth[roots[0]] = 0
        order = [int(roots[0])]
        children: list[list[int]] = [[] for _ in range(n)]
        for i in range(n):
            if parent[i] >= 0:
                children[parent[i]].append(i)
        k = 0
        while k < len(order):
            for c in children[order[k]]:
                depth[c] = depth[order[k]] + 1
                order.append(c)
            k += 1
        if len(order) != n:
            raise ValueError("the parents do not form one tree")
        self.parent = parent
        self.levels = [np.nonzero(depth == d)[0] for d in range(int(depth.max()) + 1)]

    def solve(self, diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """x with A x = rhs for every leading index: ``diag`` (…, n) the diagonal, ``off``
        (…, n) the entry A[i, parent(i)] = A[parent(i), i] (ignored at the root)."""
        d = np.array(diag, dtype=np.result_type(diag, off, rhs), copy=True)
        b = np.array(rhs, dtype=d.dtype, copy=True)
        par = self.parent
        for lv in reversed(self.levels[1:]):  # the deepest first: each node's subtree is eliminated
            f = off[..., lv] / d[..., lv]
            p = par[lv]
            # several nodes of a level may share a parent (a junction): accumulate
            at: tuple = (slice(None),) * (d.ndim - 1) + (p,)
            np.add.at(d, at, -f * off[..., lv])
            np.add.at(b, at, -f * b[..., lv])
        x = np.empty_like(b)
        r = self.levels[0]
        x[..., r] = b[..., r] / d[..., r]
        for lv in self.levels[1:]:
            x[..., lv] = (b[..., lv] - off[..., lv] * x[..., par[lv]]) / d[..., lv]
        return x
