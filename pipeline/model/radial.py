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

import copy

import numpy as np

from .linalg import DenseSPD, DenseSymmetric, SymTridiagonal, TridiagonalSPD, thomas

__all__ = ["RadialMesh", "SpectralRadial", "SymTridiagonal", "TridiagonalSPD", "radial_basis", "RADIAL_BASES"]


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
    kind = "p1"

    def operator(self, a: float, b: float) -> TridiagonalSPD:
        """Factor a·M + b·K on the free nodes (a > 0, b >= 0)."""
        return TridiagonalSPD(a * self.mass[0] + b * self.stiff[0], a * self.mass[1] + b * self.stiff[1])

    def combination(self, a: float, b: float) -> SymTridiagonal:
        """a·M + b·K on the free nodes, for products."""
        return SymTridiagonal(a * self.mass[0] + b * self.stiff[0], a * self.mass[1] + b * self.stiff[1])

    def complex_solve(self, a: np.ndarray, b: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve (a_k M + b_k K) x_k = rhs_k for complex a_k, b_k (k = first axis of a, b and
        rhs; rhs (n_k, n_free) or (n_k, n_free, cols))."""
        md, mo = self.mass
        kd, ko = self.stiff
        diag = a[:, None] * md[None] + b[:, None] * kd[None]
        off = a[:, None] * mo[None] + b[:, None] * ko[None]
        return thomas(off, diag, off, rhs)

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


class SpectralRadial:
    """A nodal spectral basis on [0, R] in x = (r/R)²: Lagrange polynomials of degree N−1 in x
    (even polynomials in r, so regularity on the axis is built in) at the Gauss–Lobatto–Legendre
    points of [0, 1] in x, with the Galerkin matrices of the weight r dr computed exactly by
    Gauss quadrature.

    In x, r dr = (R²/2) dx and ∂/∂r = (2r/R²) ∂/∂x, so

        M_ij = (R²/2) ∫₀¹ φ_i φ_j dx,   K_ij = 2 ∫₀¹ x φ_i' φ_j' dx,   m_i = (R²/2) ∫₀¹ φ_i dx.

    The nodes cluster towards the wall (dr ≈ R dx/2 there) where the boundary layer of
    thickness R/α lies, and the Womersley profile, analytic in x, converges spectrally: about
    a quarter of the P1 nodes reach the same profile and wall-shear errors
    (``tests/test_radial.py``). Same interface as :class:`RadialMesh`; the matrices are dense
    (N is a few tens), so solves and products are small matrix products.

    Parameters
    ----------
    radius_m : float
        R [m].
    n_nodes : int
        Number of nodes N including r = 0 and r = R (>= 3).
    no_slip : bool
        Whether v(R) = 0 is imposed (True whenever μ > 0).
    """

    kind = "spectral"

    def __init__(self, radius_m: float, n_nodes: int, no_slip: bool = True) -> None:
        if n_nodes < 3:
            raise ValueError("radial basis needs at least 3 nodes")
        self.R = float(radius_m)
        self.n_nodes = n = int(n_nodes)
        self.no_slip = bool(no_slip)
        x = gll_points(n)
        self.x = x
        self.r = radius_m * np.sqrt(x)
        self.r[0], self.r[-1] = 0.0, radius_m
        self._bw = _barycentric_weights(x)
        xq, wq = np.polynomial.legendre.leggauss(n + 2)
        xq, wq = 0.5 * (xq + 1.0), 0.5 * wq
        phi, dphi = self._basis(xq)  # (n_q, n)
        R2 = radius_m**2
        self.mass_full_matrix = 0.5 * R2 * (phi.T * wq) @ phi
        self.stiff_full_matrix = 2.0 * (dphi.T * (wq * xq)) @ dphi
        self.load_full = 0.5 * R2 * phi.T @ wq
        _, d_nodes = self._basis(x)
        self._grad = (2.0 * self.r / R2)[:, None] * d_nodes  # ∂/∂r at the nodes
        # ∫_0^{x_i} φ_j dx for every node i: Gauss quadrature on [0, x_i]
        sub = x[:, None] * xq[None, :]  # (n, n_q)
        phi_sub, _ = self._basis(sub.ravel())
        self._cumulative = 0.5 * R2 * np.einsum("iq,iqj->ij", x[:, None] * wq[None, :], phi_sub.reshape(n, -1, n))
        self.n_free = n - 1 if no_slip else n
        nf = self.n_free
        self._mass_free = self.mass_full_matrix[:nf, :nf]
        self._stiff_free = self.stiff_full_matrix[:nf, :nf]
        self.load = self.load_full[:nf].copy()

    def rescaled(self, radius_m: float) -> SpectralRadial:
        """The same basis on another radius [m], without its quadratures again: the mass
        matrix, the loads and the cumulative integral scale with R², ∂/∂r with 1/R, the
        stiffness matrix not at all (x = r²/R² is the basis' variable)."""
        new = copy.copy(self)
        f = float(radius_m) / self.R
        new.R = float(radius_m)
        new.r = self.r * f
        new.mass_full_matrix = self.mass_full_matrix * f**2
        new.stiff_full_matrix = self.stiff_full_matrix.copy()
        new.load_full = self.load_full * f**2
        new._grad = self._grad / f
        new._cumulative = self._cumulative * f**2
        nf = self.n_free
        new._mass_free = new.mass_full_matrix[:nf, :nf]
        new._stiff_free = new.stiff_full_matrix[:nf, :nf]
        new.load = new.load_full[:nf].copy()
        return new

    def _basis(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and x-derivatives of the Lagrange basis at the points ``xs``, (len(xs), N)."""
        x, w = self.x, self._bw
        xs = np.asarray(xs, dtype=float)
        diff = xs[:, None] - x[None, :]
        exact = np.isclose(diff, 0.0, atol=1e-15)
        diff = np.where(exact, 1.0, diff)
        t = w[None, :] / diff
        phi = t / t.sum(axis=1, keepdims=True)
        # at a node the basis is the unit vector
        rows = exact.any(axis=1)
        phi[rows] = exact[rows].astype(float)
        # derivative: φ_j'(x) = φ_j(x) (Σ_k w_k/(x−x_k)²)/(Σ_k w_k/(x−x_k)) − w_j/(x−x_j)² / Σ_k ...
        s1 = t.sum(axis=1, keepdims=True)
        s2 = (t / diff).sum(axis=1, keepdims=True)
        dphi = phi * s2 / s1 - (t / diff) / s1
        if rows.any():  # at nodes: the differentiation matrix D_ij = (w_j/w_i)/(x_i − x_j), D_ii = −Σ
            for i in np.nonzero(rows)[0]:
                k = int(np.nonzero(exact[i])[0][0])
                d = np.zeros_like(x)
                other = np.arange(x.size) != k
                d[other] = (w[other] / w[k]) / (x[k] - x[other])
                d[k] = -d[other].sum()
                dphi[i] = d
        return phi, dphi

    def interpolate(self, v_full: np.ndarray, r_m: np.ndarray) -> np.ndarray:
        """The interpolant of nodal values ``v_full`` (rows = all N nodes) at the radii
        ``r_m`` [m] (0 ≤ r ≤ R; beyond R it is the polynomial's continuation)."""
        phi, _ = self._basis((np.asarray(r_m, dtype=float) / self.R) ** 2)
        return phi @ v_full

    def transport_full_matrix(self) -> np.ndarray:
        """N_ij = ∫₀¹ x φ_j'(x) φ_i(x) dx over all nodes [-]: the Galerkin matrix of the term
        ξ ∂u/∂ξ (weight ξ dξ, ξ = r/R) that a radial coordinate scaled by a moving radius
        brings (:mod:`pipeline.model.free_boundary`). Exact (Gauss quadrature of n + 2
        points); N + Nᵀ = e_w e_wᵀ − 2 M/R², e_w the wall node."""
        n = self.n_nodes
        xq, wq = np.polynomial.legendre.leggauss(n + 2)
        xq, wq = 0.5 * (xq + 1.0), 0.5 * wq
        phi, dphi = self._basis(xq)
        return (phi.T * (wq * xq)) @ dphi

    # -- the interface of RadialMesh -------------------------------------------------------
    def operator(self, a: float, b: float) -> DenseSPD:
        """Factor a·M + b·K on the free nodes (a > 0, b >= 0); built once for each (a, b)
        (every simulation on this basis with the same fluid and time step asks for the
        same ones: a sweep over the wall), its arrays read-only."""
        cache = self.__dict__.setdefault("_operators", {})
        key = (float(a), float(b))
        if key not in cache:
            op = DenseSPD(a * self._mass_free + b * self._stiff_free)
            for arr in (op.matrix, op._inv):
                arr.setflags(write=False)
            if len(cache) >= 64:
                cache.clear()
            cache[key] = op
        return cache[key]

    def combination(self, a: float, b: float) -> DenseSymmetric:
        """a·M + b·K on the free nodes, for products."""
        return DenseSymmetric(a * self._mass_free + b * self._stiff_free)

    def complex_solve(self, a: np.ndarray, b: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve (a_k M + b_k K) x_k = rhs_k for complex a_k, b_k (see :class:`RadialMesh`)."""
        mats = a[:, None, None] * self._mass_free[None] + b[:, None, None] * self._stiff_free[None]
        if rhs.ndim == 2:
            return np.linalg.solve(mats, rhs[..., None])[..., 0]
        return np.linalg.solve(mats, rhs)

    def full(self, v_free: np.ndarray, wall=0.0) -> np.ndarray:
        """Nodal values at all N nodes from the free ones (rows), with v(R) = ``wall``."""
        if not self.no_slip:
            return v_free
        out = np.empty((self.n_nodes,) + v_free.shape[1:])
        out[:-1] = v_free
        out[-1] = wall
        return out

    def full_mass_matvec(self, f_full: np.ndarray) -> np.ndarray:
        """Rows of the free nodes of M_full f: the load of a source given at all N nodes."""
        return (self.mass_full_matrix @ f_full)[: self.n_free]

    def gradient_nodes(self, v_full: np.ndarray) -> np.ndarray:
        """∂v/∂r at the nodes (rows; columns = cells) of the interpolating polynomial; zero on
        the axis (an even function of r)."""
        return self._grad @ v_full

    def cumulative_r_integral(self, w_full: np.ndarray) -> np.ndarray:
        """I(r_i) = ∫_0^{r_i} ξ w(ξ) dξ of the interpolant of w given at all nodes, exactly."""
        return self._cumulative @ w_full


def gll_points(n: int) -> np.ndarray:
    """The n Gauss–Lobatto–Legendre points of [0, 1] (ends and the roots of P'_{n−1})."""
    inner = np.polynomial.legendre.Legendre.basis(n - 1).deriv().roots()
    return 0.5 * (np.concatenate([[-1.0], np.sort(inner.real), [1.0]]) + 1.0)


def _barycentric_weights(x: np.ndarray) -> np.ndarray:
    """Weights w_j = 1/Π_{k≠j}(x_j − x_k) of barycentric Lagrange interpolation, scaled."""
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    # product in logs for stability; the common scale cancels in the barycentric formula
    sign = np.prod(np.sign(diff), axis=1)
    logs = -np.sum(np.log(np.abs(diff)), axis=1)
    return sign * np.exp(logs - logs.max())


#: the radial discretisations by their configuration name
RADIAL_BASES = {"p1": RadialMesh, "spectral": SpectralRadial}


#: the bases built so far, by their arguments (a sweep's points share one)
_BUILT: dict[tuple, RadialMesh | SpectralRadial] = {}


def radial_basis(kind: str, radius_m: float, n_nodes: int, no_slip: bool = True):
    """The radial discretisation ``kind`` ("p1" or "spectral").

    Built once per process for each set of arguments (its quadratures cost more than a
    periodic solve) and shared: its arrays are read-only."""
    key = (kind, float(radius_m), int(n_nodes), bool(no_slip))
    if key not in _BUILT:
        built: RadialMesh | SpectralRadial = RADIAL_BASES[kind](radius_m, n_nodes, no_slip)  # type: ignore[assignment]
        for value in vars(built).values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
        if len(_BUILT) >= 64:  # a sweep over radii or node counts: keep the memory bounded
            _BUILT.clear()
        _BUILT[key] = built
    return _BUILT[key]
