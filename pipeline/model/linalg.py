"""Small linear algebra of the model: symmetric tridiagonal matrices (factored once, solved
through dense factors when small, by LAPACK when large), small dense symmetric ones (inverted
once) and a tridiagonal solver vectorised over leading axes (complex allowed). The radial and
axial discretisations, the time schemes and the periodic solve all use them; they know
nothing of the model.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["SymTridiagonal", "TridiagonalSPD", "DenseSymmetric", "DenseSPD", "thomas", "TreeSolver", "SignedSums"]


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


#: the largest symmetric tridiagonal system, and the most right-hand sides, solved through
#: dense factors: at the model's pressure systems (tens of unknowns, one column per stacked
#: system) two matrix products per solve cost less than a LAPACK call through its wrapper, and
#: need no SciPy (whose import is half the startup of a run); anything larger is solved by
#: LAPACK (``pttrf``/``pttrs``, SciPy imported then)
DENSE_MAX, DENSE_COLUMNS = 64, 3


class TridiagonalSPD(SymTridiagonal):
    """A symmetric positive definite tridiagonal matrix A = L D Lᵀ, factored once (the
    factorisation of LAPACK ``pttrf``).

    Up to :data:`DENSE_MAX` unknowns and :data:`DENSE_COLUMNS` right-hand sides a solve is
    x = L⁻ᵀ (D⁻¹ (L⁻¹ b)) with L⁻¹ formed once: the factors of A, not its inverse, so the
    solve keeps the accuracy of the substitution (L is unit lower bidiagonal with |l_i| < 1
    for the model's diagonally dominant matrices: well conditioned however ill-conditioned A
    is). The columns go to BLAS in one layout and at least two at a time, so that a column's
    numbers do not depend on the columns beside it (a system stepped alone or stacked with its
    corrections: BLAS's vector path and the other layout round differently, and the elastic
    wall's Nyquist mode would amplify that). More columns (a radial operator's cells) go to
    LAPACK ``pttrs``, column by column the same arithmetic.
    """

    def __init__(self, diag: np.ndarray, off: np.ndarray) -> None:
        super().__init__(diag, off)
        n = self.diag.size
        d, e = self.diag.tolist(), self.off.tolist()
        piv, low = [d[0]], []
        for i in range(1, n):  # pttrf's recurrence: l_i = e_i / d_i, d_{i+1} −= l_i e_i
            low.append(e[i - 1] / piv[-1])
            piv.append(d[i] - low[-1] * e[i - 1])
        if not all(v > 0 for v in piv):
            raise np.linalg.LinAlgError("tridiagonal matrix not positive definite")
        self._low, self._piv = low, piv
        self._dense: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._lapack: tuple | None = None

    def _dense_factors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._dense is None:
            n, low = len(self._piv), self._low
            linv = np.eye(n)
            for i in range(1, n):  # L⁻¹ row by row: row_i = e_i − l_{i−1} row_{i−1}
                linv[i, :i] = -low[i - 1] * linv[i - 1, :i]
            self._dense = (linv, np.ascontiguousarray(linv.T), 1.0 / np.array(self._piv))
        return self._dense

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for one or many right-hand sides (columns of b)."""
        b = np.asarray(b, dtype=float)
        if self.diag.size == 1:
            return b / self._piv[0]
        columns = 1 if b.ndim == 1 else b.shape[1]
        if self.diag.size <= DENSE_MAX and columns <= DENSE_COLUMNS:
            linv, linv_t, dinv = self._dense_factors()
            if b.ndim == 1:
                return linv_t @ (dinv * (linv @ b))
            two = np.zeros((b.shape[0], max(2, columns)), order="F")
            two[:, :columns] = b
            y = linv @ two
            y *= dinv[:, None]
            return (linv_t @ y)[:, :columns]
        if self._lapack is None:
            from scipy.linalg import lapack  # only large systems and many columns need it

            df, ef, info = lapack.dpttrf(self.diag, self.off)
            if info != 0:  # pragma: no cover - the pivots are checked above
                raise np.linalg.LinAlgError(f"tridiagonal matrix not positive definite (pttrf info {info})")
            self._lapack = (df, ef, lapack.dpttrs)
        df, ef, pttrs = self._lapack
        x, info = pttrs(df, ef, b)
        if info != 0:  # pragma: no cover - only on malformed input
            raise np.linalg.LinAlgError(f"pttrs info {info}")
        return x

    def kept_solver(self, columns: int) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
        """A right-hand-side buffer b (n, columns) and ``solve()`` → x of A x = b, for a
        time loop that solves once per step: the arithmetic of :meth:`solve` (bit for bit),
        without its per-call checks and allocations. x is a view of a buffer that the next
        call overwrites.
        """
        n = self.diag.size
        if n == 1 or n > DENSE_MAX or columns > DENSE_COLUMNS:
            b = np.zeros((n, columns), order="F")
            return b, lambda: self.solve(b)
        linv, linv_t, dinv = self._dense_factors()
        wide = max(2, columns)
        two = np.zeros((n, wide), order="F")  # the columns past ``columns`` stay zero
        y, x = np.empty((n, wide)), np.empty((n, wide))
        scale, matmul, multiply = dinv[:, None], np.matmul, np.multiply
        out = x[:, :columns]

        def solve() -> np.ndarray:
            matmul(linv, two, out=y)
            multiply(y, scale, out=y)
            matmul(linv_t, y, out=x)
            return out

        return two[:, :columns], solve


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
        #: per level below the root, whether its nodes' parents are all different (a chain's
        #: level: the elimination subtracts by plain indexing, not the slow unbuffered add)
        self.distinct = [np.unique(parent[lv]).size == lv.size for lv in self.levels[1:]]

    def solve(self, diag: np.ndarray, off: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """x with A x = rhs for every leading index: ``diag`` (…, n) the diagonal, ``off``
        (…, n) the entry A[i, parent(i)] = A[parent(i), i] (ignored at the root). The unknowns
        are worked on as the first axis (:meth:`solve_rows`: each level's rows contiguous, the
        same operations in the same order as along the last, at half the cost for many
        systems); the result is (…, n) again (a view)."""
        dtype = np.result_type(diag, off, rhs)
        d = np.array(np.moveaxis(np.asarray(diag), -1, 0), dtype=dtype, order="C", copy=True)
        b = np.array(np.moveaxis(np.asarray(rhs), -1, 0), dtype=dtype, order="C", copy=True)
        o = np.ascontiguousarray(np.moveaxis(np.asarray(off), -1, 0))
        return np.moveaxis(self.solve_rows(d, o, b), 0, -1)

    def solve_rows(self, d: np.ndarray, o: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`solve` with the unknowns as the first axis: ``d``, ``o``, ``b`` (n, …),
        C-ordered, of the result's type; ``d`` and ``b`` are overwritten (the elimination works
        in them). Returns x (n, …)."""
        par = self.parent
        for lv, distinct in zip(reversed(self.levels[1:]), reversed(self.distinct), strict=True):
            # the deepest first: each node's subtree is eliminated
            f = o[lv] / d[lv]
            p = par[lv]
            if distinct:
                d[p] -= f * o[lv]
                b[p] -= f * b[lv]
                continue
            # several nodes of a level share a parent (a junction): accumulate
            np.add.at(d, p, -f * o[lv])
            np.add.at(b, p, -f * b[lv])
        x = np.empty_like(b)
        r = self.levels[0]
        x[r] = b[r] / d[r]
        for lv in self.levels[1:]:
            x[lv] = (b[lv] - o[lv] * x[par[lv]]) / d[lv]
        return x


class SignedSums:
    """y = A x for a sparse A whose entries are all ±1 (a network's storage and cell flows into
    its pressure unknowns, a harmonic system's diagonal), with the very sums of SciPy's CSR
    product (each row's entries in their stored order, added to 0.0 in turn) in a few NumPy
    calls over the rows: slot j holds every row's j-th entry. Without SciPy: its dispatch
    around a product cost a small network's step more than the sums, and its import a
    semi-discrete run a sixth of its time.

    Parameters
    ----------
    indptr, indices, data : ndarray
        The CSR arrays of A (n_rows, n_cols), ``data`` ±1.
    n_cols : int
    """

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, n_cols: int) -> None:
        data = np.asarray(data, dtype=float)
        if not np.all(np.abs(data) == 1.0):
            raise ValueError("SignedSums takes a matrix of ±1 entries")
        indptr, indices = np.asarray(indptr), np.asarray(indices)
        counts = np.diff(indptr)
        n_rows = counts.size
        self.n_rows, self.n_cols = n_rows, int(n_cols)
        #: x at [:n], −x at [n:2n], 0.0 at [2n] (:meth:`apply_kept`): the caller writes x into :attr:`x`
        self._buf = np.zeros(2 * self.n_cols + 1)
        self.x = self._buf[: self.n_cols]
        self._y = np.empty(n_rows)  # :meth:`apply_kept`'s answer, overwritten by the next
        zero = 2 * self.n_cols
        #: per slot, every row's entry into the buffer (its zero where the row has fewer)
        self._slots = []
        #: per slot and sign, (rows, or None for all, columns, sign) (:meth:`apply`)
        self._groups: list[tuple[np.ndarray | None, np.ndarray, float]] = []
        for j in range(int(counts.max(initial=0))):
            has = counts > j
            entry = indptr[:-1][has] + j
            col = indices[entry] + np.where(data[entry] < 0, self.n_cols, 0)
            slot = np.full(n_rows, zero, dtype=np.intp)
            slot[has] = col
            self._slots.append(slot)
            rows = np.nonzero(has)[0]
            for sign in (1.0, -1.0):
                sel = data[entry] == sign
                if sel.any():
                    every = bool(sel.all()) and rows.size == n_rows
                    self._groups.append((None if every else rows[sel], indices[entry[sel]], sign))

    @classmethod
    def of(cls, rows: np.ndarray, cols: np.ndarray, signs: np.ndarray, n_rows: int, n_cols: int) -> SignedSums:
        """The sums of the matrix with entries ``signs`` at (``rows``, ``cols``) (no two at one
        place) in the order of SciPy's canonical CSR form (by row, then column)."""
        rows, cols = np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)
        order = np.lexsort((cols, rows))
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n_rows))])
        return cls(indptr, cols[order], np.asarray(signs, dtype=float)[order], n_cols)

    def apply_kept(self) -> np.ndarray:
        """A x of the x written into :attr:`x`, in a kept array (overwritten by the next call)."""
        buf, n, y = self._buf, self.n_cols, self._y
        np.negative(buf[:n], out=buf[n : 2 * n])
        if not self._slots:
            y[:] = 0.0
            return y
        buf.take(self._slots[0], out=y)
        y += 0.0  # the sum begins at 0.0 (a −0.0 entry gives +0.0)
        for slot in self._slots[1:]:
            y += buf.take(slot)
        return y

    def apply(self, x: np.ndarray) -> np.ndarray:
        """A x of any x (n_cols, …) (a new array (n_rows, …)): the same sums, a slot's rows of one
        sign at a time."""
        x = np.asarray(x)
        y = np.zeros((self.n_rows,) + x.shape[1:], dtype=np.result_type(x, float))
        for rows, cols, sign in self._groups:
            part = x.take(cols, axis=0)
            if rows is None:
                if sign > 0:
                    y += part
                else:
                    y -= part
            elif sign > 0:
                y[rows] += part
            else:
                y[rows] -= part
        return y
