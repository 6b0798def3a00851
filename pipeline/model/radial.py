"""The radial operator: linear finite elements in r with the axisymmetric weight r dr.

Every radial problem of the model, (5.1)₂, (5.3)₂ and (5.6), is a heat equation

    ρ ∂v/∂t − μ (1/r) ∂/∂r (r ∂v/∂r) = f(r, t),   v bounded at r = 0, v(R) = 0,

one per axial cell, all with the same matrices. Nodes cluster towards the wall,
r_i = R sin(π i / (2(N−1))), so that the viscous boundary layer of thickness R/α (α the
Womersley number) is resolved with few nodes while the mesh stays a smooth map of a uniform
one (P1 elements keep their O(N⁻²) convergence on it).

With μ = 0 there is no no-slip condition (the equation has no r-derivatives left) and the
wall node is a free unknown: the flow is then exactly plug flow.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["RadialMesh", "SymTridiagonal", "TridiagonalSPD"]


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
        d, e, info = lapack.dpttrf(self.diag, self.off)
        if info != 0:
            raise np.linalg.LinAlgError(f"tridiagonal matrix not positive definite (pttrf info {info})")
        self._d, self._e = d, e

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b for one or many right-hand sides (columns of b)."""
        x, info = lapack.dpttrs(self._d, self._e, b)
        if info != 0:  # pragma: no cover - only on malformed input
            raise np.linalg.LinAlgError(f"pttrs info {info}")
        return x


class RadialMesh:
    """P1 finite elements on [0, R] with the weight r dr.

    Parameters
    ----------
    radius_m : float
        R [m].
    n_nodes : int
        Number of nodes N including r = 0 and r = R (>= 3).
    no_slip : bool
        Whether v(R) = 0 is imposed (True whenever μ > 0).

    Attributes
    ----------
    r : ndarray
        All node radii [m], r[0] = 0, r[-1] = R.
    n_free : int
        Number of unknowns (N−1 with no-slip, else N).
    mass_full, stiff_full : tuple of ndarray
        (diagonal, off-diagonal) of ∫φ_iφ_j r dr [m²] and ∫φ_i'φ_j' r dr [-] over all nodes.
    load : ndarray
        m_i = ∫φ_i r dr [m²] over the free nodes: the load of a uniform forcing, and the
        weights of ∫ v r dr = m·v (exact for P1 functions).
    """

    def __init__(self, radius_m: float, n_nodes: int, no_slip: bool = True) -> None:
        if n_nodes < 3:
            raise ValueError("radial mesh needs at least 3 nodes")
        self.R = float(radius_m)
        self.n_nodes = int(n_nodes)
        self.no_slip = bool(no_slip)
        s = np.arange(n_nodes) / (n_nodes - 1)
        r = radius_m * np.sin(0.5 * np.pi * s)
        r[0], r[-1] = 0.0, radius_m
        self.r = r
        h = np.diff(r)
        ra, rb = r[:-1], r[1:]
        md = np.zeros(n_nodes)
        md[:-1] += h * (3 * ra + rb) / 12.0
        md[1:] += h * (ra + 3 * rb) / 12.0
        mo = h * (ra + rb) / 12.0
        kd = np.zeros(n_nodes)
        kw = (ra + rb) / (2.0 * h)
        kd[:-1] += kw
        kd[1:] += kw
        ko = -kw
        ld = np.zeros(n_nodes)
        ld[:-1] += h * (2 * ra + rb) / 6.0
        ld[1:] += h * (ra + 2 * rb) / 6.0
        self.mass_full = (md, mo)
        self._mass_full_op = SymTridiagonal(md, mo)
        self.stiff_full = (kd, ko)
        self.h = h
        self.n_free = n_nodes - 1 if no_slip else n_nodes
        nf = self.n_free
        self.mass = (md[:nf].copy(), mo[: nf - 1].copy())
        self.stiff = (kd[:nf].copy(), ko[: nf - 1].copy())
        self.load = ld[:nf].copy()
        self.load_full = ld
        # coefficients of gradient_nodes and cumulative_r_integral, computed once
        h0, h1 = r[1:-1] - r[:-2], r[2:] - r[1:-1]
        self._g_abc = (
            (-h1 / (h0 * (h0 + h1)))[:, None],
            ((h1 - h0) / (h0 * h1))[:, None],
            (h0 / (h1 * (h0 + h1)))[:, None],
        )
        hA, hB = r[-1] - r[-2], r[-2] - r[-3]
        self._g_wall = (hA / (hB * (hA + hB)), -(hA + hB) / (hA * hB), (2 * hA + hB) / (hA * (hA + hB)))
        self._int_a = (h * (2 * ra + rb) / 6.0)[:, None]
        self._int_b = (h * (ra + 2 * rb) / 6.0)[:, None]

    # ---------------------------------------------------------------------------------
    def operator(self, a: float, b: float) -> TridiagonalSPD:
        """Factor a·M + b·K on the free nodes (a > 0, b >= 0)."""
        return TridiagonalSPD(a * self.mass[0] + b * self.stiff[0], a * self.mass[1] + b * self.stiff[1])

    def full(self, v_free: np.ndarray, wall=0.0) -> np.ndarray:
        """Nodal values at all N nodes from the free ones (rows), with v(R) = ``wall``."""
        if not self.no_slip:
            return v_free
        shape = (self.n_nodes,) + v_free.shape[1:]
        out = np.empty(shape)
        out[:-1] = v_free
        out[-1] = wall
        return out

    def full_mass_matvec(self, f_full: np.ndarray) -> np.ndarray:
        """Rows of the free nodes of M_full f, f given at all N nodes: the load of a P1 source."""
        return self._mass_full_op.matvec(f_full)[: self.n_free]

    def gradient_nodes(self, v_full: np.ndarray) -> np.ndarray:
        """∂v/∂r at the nodes (rows; columns = cells) [1/m · unit of v], second order on the
        smooth mesh.

        Interior nodes: derivative of the parabola through three neighbours; r = 0: zero by
        symmetry; r = R: one-sided three-point formula.
        """
        a, b, c = self._g_abc
        g = np.empty_like(v_full)
        g[1:-1] = a * v_full[:-2] + b * v_full[1:-1] + c * v_full[2:]
        g[0] = 0.0
        wa, wb, wc = self._g_wall
        g[-1] = wa * v_full[-3] + wb * v_full[-2] + wc * v_full[-1]
        return g

    def cumulative_r_integral(self, w_full: np.ndarray) -> np.ndarray:
        """I(r_i) = ∫_0^{r_i} ξ w(ξ) dξ for a P1 function w given at all nodes (rows; columns =
        cells), exactly."""
        out = np.zeros_like(w_full)
        np.cumsum(self._int_a * w_full[:-1] + self._int_b * w_full[1:], axis=0, out=out[1:])
        return out
