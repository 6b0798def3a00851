"""The zeroth-order problem (5.1)–(5.2) on a network, discretised as on one vessel and
assembled over the whole tree: the Crank–Nicolson step (:meth:`NetworkOperator.step`) and
the systems of the periodic solve (:meth:`NetworkOperator.harmonic_systems`).

Radial: every vessel has its own number of radial nodes (by default from its own Womersley
number, :func:`~pipeline.model.resolution.default_numerics`); the vessels with the same
number share one radial basis of the unit radius (a :class:`RadialGroup`: spectral or P1,
the free nodes' mass M₁, stiffness K₁ and load m₁), which is exact for every radius since
M_R = R² M₁, m_R = R² m₁ and K does not depend on R (both bases are maps of [0, 1]).
In the generalised eigenbasis K₁ Φ = M₁ Φ Λ, Φᵀ M₁ Φ = I, the profile v = Φ w of every cell
decouples into modes: the Crank–Nicolson heat step of a cell of radius R is

    (ρR²/Δt + μλ_i/2) w_i^{n+1} = (ρR²/Δt − μλ_i/2) w_i^n − R² m̂_i G,   m̂ = Φᵀ m₁,

i.e. w^{n+1} = a w^n − b G elementwise over the whole network, and Q = 2πR² m̂·w. The same
arithmetic as one vessel's radial solves in another basis (equal to round-off,
``tests/test_network.py``). The modal arrays are (n_free, N_c) with n_free the largest
vessel's: a cell of a vessel with fewer modes has a = b = m̂ = 0 beyond its own, so those
stay zero and the step stays elementwise; what sums over the modes of every harmonic (the
periodic solve's σ and ŵ, :meth:`NetworkOperator.modal_sum`) runs group by group over the
group's own modes only, so its cost is the total number of modes, not N_c × n_free.

Axial and mass: each vessel's staggered grid; node k of vessel v has the lumped length V_k
and W_k = 2πR_k V_k (so W_k ∂η_k/∂t is its volume change). Over a step the mass balance of a
pressure unknown P sums its members (one node, or the members of a junction):

    Σ_k W_k (P − C_k η_k^n)/(γ_k Δt) = Σ_k (Q*_in − Q*_out)_k − Σ_cells S_c ∂G_c − (Y P − b),

with Q^{n+1/2} = Q* − S G of every cell, γ = C/2 + D/Δt, and η_k^{n+1} = η_k^n + (P − C_k η_k^n)/γ_k.
This is the single vessel's system multiplied by 2πR, so one symmetric positive definite
sparse matrix over the whole tree, factored once (SuperLU with a minimum-degree ordering,
which eliminates a tree without fill: cost linear in the cells).
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from .ends import BoundEnd
from .linalg import SignedSums, TreeSolver
from .network import NetworkProblem, Numbering
from .radial import radial_basis

__all__ = ["NetworkOperator", "RadialGroup", "unit_basis", "vessel_radial_nodes"]

#: at most this many flux ends step in Python floats (a vessel's or a bifurcation's ends: one
#: NumPy call on one or two elements costs more than the arithmetic), more as arrays
FEW_ENDS = 4


def unit_basis(kind: str, n_nodes: int, no_slip: bool):
    """The radial basis on the unit radius and its free nodes' dense M₁, K₁, m₁."""
    basis = radial_basis(kind, 1.0, n_nodes, no_slip)
    nf = basis.n_free
    if kind == "spectral":
        M, K = basis._mass_free, basis._stiff_free
    else:
        M = np.diag(basis.mass[0]) + np.diag(basis.mass[1], 1) + np.diag(basis.mass[1], -1)
        K = np.diag(basis.stiff[0]) + np.diag(basis.stiff[1], 1) + np.diag(basis.stiff[1], -1)
    return basis, np.asarray(M, dtype=float)[:nf, :nf], np.asarray(K, dtype=float)[:nf, :nf], basis.load.copy()


#: K₁Φ = M₁ΦΛ of the spectral unit bases of 3 to 40 nodes with no slip, as SciPy's
#: ``scipy.linalg.eigh`` gave them (``tools/radial_eigen_table.py`` writes the file): SciPy's
#: import is about a sixth of a semi-discrete run (its array-API layer imports NumPy's test and
#: f2py modules), and this is its only use there
EIGEN_TABLE = Path(__file__).with_name("radial_eigen.npz")
_eigen_table: Any = None


def eigen_key(K1: np.ndarray, M1: np.ndarray) -> str:
    """The key of a generalised eigenproblem in :data:`EIGEN_TABLE`: a digest of its matrices."""
    return hashlib.sha256(np.ascontiguousarray(K1).tobytes() + np.ascontiguousarray(M1).tobytes()).hexdigest()[:24]


def generalized_eigh(K1: np.ndarray, M1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Λ, Φ) with K₁Φ = M₁ΦΛ, Φᵀ M₁ Φ = I: from :data:`EIGEN_TABLE` where it holds these very
    matrices (their digest: a basis built otherwise is never taken for one in the table), else
    ``scipy.linalg.eigh``."""
    global _eigen_table
    if _eigen_table is None:  # read whole and closed: no open file shared with forked workers
        _eigen_table = {}
        if EIGEN_TABLE.exists():
            with np.load(EIGEN_TABLE) as table:
                _eigen_table = {name: table[name] for name in table.files}
    key = eigen_key(K1, M1)
    if f"{key}_lam" in _eigen_table:
        return _eigen_table[f"{key}_lam"], _eigen_table[f"{key}_phi"]
    import scipy.linalg

    return scipy.linalg.eigh(K1, M1)


def vessel_radial_nodes(problem: NetworkProblem, radial_nodes: int | dict[str, int]) -> dict[str, int]:
    """Every vessel's radial nodes from one count for all or a count per vessel name."""
    if isinstance(radial_nodes, dict):
        return {s.name: int(radial_nodes[s.name]) for s in problem.segments}
    return {s.name: int(radial_nodes) for s in problem.segments}


@dataclass
class RadialGroup:
    """The vessels of a network with the same number of radial nodes: their unit basis
    (free nodes' M₁, K₁, m₁), its eigenbasis K₁ Φ = M₁ Φ Λ, m̂ = Φᵀ m₁, and their cells
    (``cells``: an index array into the network's cells, or ``slice(None)`` when the group is
    the whole network, so that a uniform network's arithmetic is the one basis's)."""

    n_nodes: int
    basis: Any
    M1: np.ndarray
    K1: np.ndarray
    m1: np.ndarray
    lam: np.ndarray
    phi: np.ndarray
    mhat: np.ndarray
    vessels: tuple[int, ...]
    cells: Any

    @property
    def n_free(self) -> int:
        return int(self.lam.size)


class NetworkOperator:
    """The discrete zeroth-order operator of a network (module docstring).

    Parameters
    ----------
    problem : NetworkProblem
    cells : dict of str -> int
        Axial cells per vessel (even).
    radial_nodes : int or dict of str -> int
        Radial nodes of every vessel, or per vessel name.
    radial_kind : str
        "spectral" or "p1".
    dt_s : float
        Δt [s] (Crank–Nicolson, θ = 1/2).
    """

    def __init__(
        self,
        problem: NetworkProblem,
        cells: dict[str, int],
        radial_nodes: int | dict[str, int],
        radial_kind: str,
        dt_s: float,
    ) -> None:
        self.problem = problem
        self.dt = dt = float(dt_s)
        fl = problem.fluid
        self.rho, self.mu = rho, mu = fl.density_kg_m3, fl.viscosity_pa_s
        self.num = num = Numbering.of(problem, cells)
        #: radial nodes per vessel name
        self.radial_nodes = nodes = vessel_radial_nodes(problem, radial_nodes)
        counts = sorted(set(nodes.values()))
        self.groups: list[RadialGroup] = []
        #: the group of every vessel (index into ``groups``)
        self.vessel_group = np.zeros(len(problem.segments), dtype=int)
        for n in counts:
            basis, M1, K1, m1 = unit_basis(radial_kind, n, mu > 0)
            lam, phi = generalized_eigh(K1, M1)
            vs = tuple(v for v, s in enumerate(problem.segments) if nodes[s.name] == n)
            self.vessel_group[list(vs)] = len(self.groups)
            sel = (
                slice(None)
                if len(counts) == 1
                else np.concatenate([np.arange(num.cell_start[v], num.cell_start[v + 1]) for v in vs])
            )
            self.groups.append(RadialGroup(n, basis, M1, K1, m1, lam, phi, phi.T @ m1, vs, sel))
        n_free = max(g.n_free for g in self.groups)
        # per cell and mode: λ and m̂ of the cell's own basis, zero beyond its modes
        lam, mhat = (np.zeros((n_free, num.n_cells)) for _ in range(2))
        has = np.zeros((n_free, num.n_cells), dtype=bool)
        for g in self.groups:
            lam[: g.n_free, g.cells] = g.lam[:, None]
            mhat[: g.n_free, g.cells] = g.mhat[:, None]
            has[: g.n_free, g.cells] = True
        # nodes and cells of every vessel
        R_n, C_n, D_n, V_n, R_c, dz_c = [], [], [], [], [], []
        for s, k in zip(problem.segments, num.cells, strict=True):
            sn = np.linspace(0.0, 1.0, k + 1)
            r, c, d = s.at(sn)
            dz = s.vessel.length_m / k
            vol = np.full(k + 1, dz)
            vol[0] = vol[-1] = 0.5 * dz
            R_n.append(r)
            C_n.append(c)
            D_n.append(d)
            V_n.append(vol)
            R_c.append(0.5 * (r[:-1] + r[1:]))
            dz_c.append(np.full(k, dz))
        self.R_node, self.C, self.D, self.vol = (np.concatenate(a) for a in (R_n, C_n, D_n, V_n))
        self.R_cell, self.dz = np.concatenate(R_c), np.concatenate(dz_c)
        self.W = 2.0 * math.pi * self.R_node * self.vol
        self.gamma = 0.5 * self.C + self.D / dt
        # the modal heat step of every cell: w' = a w − b G, Q = 2πR² m̂·w (a = b = 0 on the
        # modes a cell does not have: they stay zero, and the periodic solve's 1/(z − a) is finite)
        R2 = self.R_cell**2
        den = rho * R2[None, :] / dt + 0.5 * mu * lam
        self.a = np.where(has, (rho * R2[None, :] / dt - 0.5 * mu * lam) / den, 0.0)
        self.b = R2[None, :] * mhat / den
        self.q_row = 2.0 * math.pi * R2[None, :] * mhat  # Q = Σ_i q_row_i w_i
        self.qstar = 0.5 * self.q_row * (1.0 + self.a)  # Q* = π R² Σ m̂ (1 + a) w
        self.S = 0.5 * (self.q_row * self.b).sum(axis=0)
        # the ends bound to the step, and as the corrections see them (the same laws
        # without forcing: same admittance and state recurrence, no data)
        self.flux_ends = [(node, p, BoundEnd(e, dt, 0.5)) for node, p, e in num.flux]
        self.flux_ends1 = [(node, p, BoundEnd(e.homogeneous(), dt, 0.5)) for node, p, e in num.flux]
        self.dir_ends = [(node, p, e) for node, p, e in num.dirichlet]
        self.stateful = [i for i, (_, _, b) in enumerate(self.flux_ends) if b.stateful]
        # the wall shear of a cell's profile (the single vessel's consistent reaction of the
        # wall node, CoupledSystem.wall_shear_rate, in the unit basis): with ψ₁ = M₁⁻¹m₁,
        # R ∂v/∂r|_R = −(K₁ψ₁)·v + G R²(1/2 − m₁·ψ₁)/μ; in modes v = Φ w; per group
        self._shear = []
        for g in self.groups:
            psi = np.linalg.solve(g.M1, g.m1)
            self._shear.append(((g.K1 @ psi) @ g.phi, 0.5 - float(g.m1 @ psi)))  # (K₁ψ₁)·Φ, 1/2 − m₁·ψ₁
        #: which modes every cell has (n_free, N_c), their λ and m̂ (zero beyond a cell's own),
        #: and every cell's group (N_c,)
        self.has, self.lam_cell, self.mhat_cell = has, lam, mhat
        self.cell_group = np.repeat(self.vessel_group, num.cells)
        self.den = np.where(has, den, 1.0)  # a load's modal divisor (1 where a cell has no mode: its load is 0)
        self._assemble()

    # -- the radial groups ------------------------------------------------------------------
    @property
    def uniform(self) -> bool:
        """Whether every vessel has the same radial nodes (one group)."""
        return len(self.groups) == 1

    def _one_group(self) -> RadialGroup:
        if not self.uniform:
            raise ValueError("the vessels have different radial nodes: use the operator's groups")
        return self.groups[0]

    @property
    def basis(self):
        """The unit radial basis of a network whose vessels share one (else ValueError)."""
        return self._one_group().basis

    @property
    def phi(self) -> np.ndarray:
        """Φ of a network whose vessels share one radial basis (else ValueError)."""
        return self._one_group().phi

    @property
    def lam(self) -> np.ndarray:
        """Λ (n_free,) of a network whose vessels share one radial basis (else ValueError)."""
        return self._one_group().lam

    @property
    def mhat(self) -> np.ndarray:
        """m̂ = Φᵀ m₁ (n_free,) of a network whose vessels share one radial basis (else ValueError)."""
        return self._one_group().mhat

    def modal_sum(self, coef: np.ndarray, top: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Σ_i coef_ic top_k/(z_k − a_ic) over every cell's own modes at the harmonics z
        (K,), (K, N_c) complex: group by group, so the cost is K times the network's modes."""
        z = np.asarray(z, dtype=complex)[:, None, None]
        top = np.asarray(top, dtype=complex)[:, None, None]
        out = np.empty((z.shape[0], self.num.n_cells), dtype=complex)
        for g in self.groups:
            a = self.a[: g.n_free, g.cells]
            out[:, g.cells] = np.einsum("ic,kic->kc", coef[: g.n_free, g.cells], top / (z - a[None]))
        return out

    # -- assembly ---------------------------------------------------------------------------
    def _terms(self):
        """Rows, columns and sources of the matrix terms: every node's storage term, every
        cell's four conductance entries, every flux end's admittance."""
        num = self.num
        pid = num.pid
        pl, pr = pid[num.left], pid[num.right]
        nn, nc, ne = num.n_nodes, num.n_cells, len(self.flux_ends)
        fe = np.array([p for _, p, _ in self.flux_ends], dtype=int)
        rows = np.concatenate([pid, pl, pr, pl, pr, fe])
        cols = np.concatenate([pid, pl, pr, pr, pl, fe])
        src = np.concatenate(
            [
                np.arange(nn),
                nn + np.arange(nc),
                nn + np.arange(nc),
                nn + np.arange(nc),
                nn + np.arange(nc),
                nn + nc + np.arange(ne),
            ]
        )
        sign = np.concatenate([np.ones(nn), np.ones(nc), np.ones(nc), -np.ones(nc), -np.ones(nc), np.ones(ne)])
        return rows, cols, src, sign, nn + nc + ne

    def _assemble(self) -> None:
        num = self.num
        na = num.n_active
        rows, cols, src, sign, n_src = self._terms()
        self._n_src = n_src
        act = (rows < na) & (cols < na)
        coup = (rows < na) & (cols >= na)
        # the active block: a fixed CSC pattern and the matrix taking source values to its data
        key = cols[act].astype(np.int64) * na + rows[act]
        uniq, inv = np.unique(key, return_inverse=True)
        self._indices = (uniq % na).astype(np.int32)
        self._indptr = np.searchsorted(uniq // na, np.arange(na + 1)).astype(np.int32)
        self._data_terms = (sign[act], inv, src[act], uniq.size)
        n_coup = int(coup.sum())
        self._to_coupling = SignedSums.of(np.arange(n_coup), src[coup], sign[coup], n_coup, n_src)
        self._coup_rows, self._coup_cols = rows[coup], cols[coup] - na
        # the step's matrix and its couplings to the Dirichlet unknowns (SciPy's, on first use)
        self._step_vals = self._sources(
            self.W / (self.gamma * self.dt), self.S / self.dz, np.array([b.Y for _, _, b in self.flux_ends])
        )
        # the right-hand side: storage of every node and the cells' Q* into their nodes
        nn, nc = num.n_nodes, num.n_cells
        node_act = num.pid < na
        r_act, l_act = num.pid[num.right] < na, num.pid[num.left] < na
        self._gather_terms = (num.pid[node_act], np.nonzero(node_act)[0])
        self._div_terms = (
            np.concatenate([num.pid[num.right][r_act], num.pid[num.left][l_act]]),
            np.concatenate([np.nonzero(r_act)[0], np.nonzero(l_act)[0]]),
            np.concatenate([np.ones(r_act.sum()), -np.ones(l_act.sum())]),
        )
        (g_rows, g_cols), (d_rows, d_cols, d_signs) = self._gather_terms, self._div_terms
        self._rhs_sums = SignedSums.of(
            np.concatenate([g_rows, d_rows]),
            np.concatenate([g_cols, nn + d_cols]),
            np.concatenate([np.ones(g_rows.size), d_signs]),
            na,
            nn + nc,
        )
        self.storage = self.W * self.C / (self.gamma * self.dt)
        self.flux_rows = np.array([p for _, p, _ in self.flux_ends], dtype=int)
        self.flux_nodes = np.array([n for n, _, _ in self.flux_ends], dtype=int)
        self.dir_nodes = np.array([n for n, _, _ in self.dir_ends], dtype=int)
        self.elastic_dir = np.array([self.D[n] == 0.0 for n in self.dir_nodes], dtype=bool)
        self._elastic_dir_any = bool(self.elastic_dir.any())
        # index arrays the step uses every time (a list index is converted on every use)
        self._stateful_idx = np.array(self.stateful, dtype=int)
        self._stateful_nodes = self.flux_nodes[self._stateful_idx]
        # the active unknowns as a tree (edges: the cells between two of them), for the
        # periodic solve's elimination over all harmonics at once (linalg.TreeSolver)
        pl, pr = num.pid[num.left], num.pid[num.right]
        inner = (pl < na) & (pr < na)
        adj: list[list[tuple[int, int]]] = [[] for _ in range(na)]
        for c in np.nonzero(inner)[0].tolist():
            a_, b_ = int(pl[c]), int(pr[c])
            adj[a_].append((b_, c))
            adj[b_].append((a_, c))
        parent = np.full(na, -1)
        via = np.zeros(na, dtype=int)
        seen = np.zeros(na, dtype=bool)
        stack = [0] if na else []
        if na:
            seen[0] = True
        while stack:
            i = stack.pop()
            for j, c in adj[i]:
                if not seen[j]:
                    seen[j], parent[j], via[j] = True, i, c
                    stack.append(j)
        self.tree = TreeSolver(parent) if na else None
        self.tree_cell = via
        diag_terms = rows == cols
        keep = diag_terms & (rows < na)
        self._to_diag = SignedSums.of(rows[keep], src[keep], sign[keep], na, n_src)

    # -- SciPy's sparse matrices, on first use (the step's factor; the free boundary's and the
    # corrections' periodic solve): a semi-discrete run builds none ---------------------------
    @functools.cached_property
    def _to_data(self):
        import scipy.sparse as sp

        signs, inv, src, n_data = self._data_terms
        return sp.csr_matrix((signs, (inv, src)), shape=(n_data, self._n_src))

    @functools.cached_property
    def matrix(self):
        """The step's matrix over the active pressure unknowns (CSC)."""
        return self._active(self._step_vals)

    @functools.cached_property
    def coupling(self):
        """The step's couplings of the active unknowns to the Dirichlet ones (CSR)."""
        import scipy.sparse as sp

        shape = (self.num.n_active, self.num.n_dirichlet)
        terms = self._to_coupling.apply(self._step_vals)
        return sp.csr_matrix((terms, (self._coup_rows, self._coup_cols)), shape=shape)

    @functools.cached_property
    def gather(self):
        """Every node's term into its pressure unknown (CSR, (N_a, N_n))."""
        import scipy.sparse as sp

        rows, cols = self._gather_terms
        return sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(self.num.n_active, self.num.n_nodes))

    @functools.cached_property
    def divergence(self):
        """Every cell's flow into its right and out of its left pressure unknown (CSR, (N_a, N_c))."""
        import scipy.sparse as sp

        rows, cols, signs = self._div_terms
        return sp.csr_matrix((signs, (rows, cols)), shape=(self.num.n_active, self.num.n_cells))

    @functools.cached_property
    def _rhs_op(self):
        """The nodes' storage and the cells' flows into the pressure unknowns (CSR: the matrix
        whose sums :attr:`_rhs_sums` takes)."""
        import scipy.sparse as sp

        return sp.hstack([self.gather, self.divergence], format="csr")

    @functools.cached_property
    def lu(self):
        """The step's matrix factored (SuperLU, minimum-degree ordering), on the first step: the
        semi-discrete periodic solution takes no step."""
        import scipy.sparse.linalg as spla

        return spla.splu(self.matrix, permc_spec="MMD_AT_PLUS_A")

    def _sources(self, node_vals, cell_vals, end_vals) -> np.ndarray:
        return np.concatenate([np.broadcast_to(node_vals, (self.num.n_nodes,)), cell_vals, end_vals])

    def _active(self, vals: np.ndarray):
        """The active block of the matrix with the source values ``vals`` (SciPy's CSC)."""
        import scipy.sparse as sp

        na = self.num.n_active
        return sp.csc_matrix((self._to_data @ vals, self._indices, self._indptr), shape=(na, na))

    # -- end data ---------------------------------------------------------------------------
    def dirichlet_pressures(self, t_s: np.ndarray) -> np.ndarray:
        """Given pressures of the Dirichlet ends at the times ``t_s`` [Pa] (len(t), N_d)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out = np.zeros((t.size, self.num.n_dirichlet))
        for i, (_, _, e) in enumerate(self.dir_ends):
            out[:, i] = e.pressure(t)
        return out

    def bound_flux_ends(self, correction: bool = False) -> list:
        """(node, pressure index, BoundEnd) of every flux end, of the zeroth order or as the
        corrections see them (the laws without forcing)."""
        return self.flux_ends1 if correction else self.flux_ends

    def flux_offsets(self, t_s: np.ndarray, correction: bool = False) -> np.ndarray:
        """d of b = c x + d of every flux end between the levels ``t_s`` [m³/s] (K, N_f)."""
        t = np.asarray(t_s, dtype=float)
        ends = self.bound_flux_ends(correction)
        out = np.zeros((t.size - 1, len(ends)))
        for i, (_, _, b) in enumerate(ends):
            out[:, i] = b.offsets(t)
        return out

    def state_coefficients(self, correction: bool = False) -> tuple[np.ndarray, ...]:
        """(A, B, e, c) of the stateful flux ends, arrays over them."""
        ends = self.bound_flux_ends(correction)
        bs = [ends[i][2] for i in self.stateful]
        return tuple(np.array([getattr(b, k) for b in bs], dtype=float) for k in ("A", "B", "e", "c"))

    def initial_states(self, correction: bool = False) -> np.ndarray:
        ends = self.bound_flux_ends(correction)
        return np.array([ends[i][2].end.initial_state() for i in self.stateful], dtype=float)

    def wall_shear_rate(self, w: np.ndarray, grad: np.ndarray) -> np.ndarray:
        """∂v/∂r at r = R of every cell [1/s] from modal velocities (…, n_free, N_c) and the
        cells' forcing gradient (…, N_c) [Pa/m] (the single vessel's
        :meth:`~pipeline.model.coupled.CoupledSystem.wall_shear_rate`)."""
        if self.mu == 0:
            return np.zeros_like(grad)
        R = self.R_cell
        out = np.empty(np.broadcast_shapes(w.shape[:-2] + w.shape[-1:], grad.shape))
        for g, (row, gg) in zip(self.groups, self._shear, strict=True):
            c = g.cells
            Rc = R[c]
            out[..., c] = (
                -np.einsum("i,...ic->...c", row, w[..., : g.n_free, c]) + grad[..., c] * Rc * Rc * gg / self.mu
            ) / Rc
        return out

    def modal_load(self, load: np.ndarray) -> np.ndarray:
        """A momentum source's load at the free radial nodes (…, n_free, N_c) [Pa·m] as the
        modal increment of a Crank–Nicolson step, Φᵀ load / (ρR²/Δt + μλ/2) [m/s] (each cell
        in its own basis; zero on the modes it does not have)."""
        if self.uniform:
            return np.einsum("ri,...rc->...ic", self.phi, load) / self.den
        out = np.zeros(load.shape[:-2] + self.a.shape)
        for g in self.groups:
            nf, c = g.n_free, g.cells
            out[..., :nf, c] = np.einsum("ri,...rc->...ic", g.phi, load[..., :nf, c]) / self.den[:nf, c]
        return out

    # -- one step -------------------------------------------------------------------------------
    def step(
        self, eta, w, x, p_dir_mid, p_dir_new, d_flux, src: dict | None = None, correction: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One Crank–Nicolson step (in place for ``eta``, ``w``, ``x``).

        With ``src`` the step is a correction's (5.3): the single vessel's sources
        (:class:`~pipeline.model.coupled.StepSources`) on the network's numbering, each
        optional, at t^{n+1/2}: ``q`` the pressure-law offset at the nodes [Pa] (``q_new`` at
        t^{n+1} for an elastic Dirichlet end), ``s`` the mass source at the nodes [m/s],
        ``e`` the uniform cell forcing added to the gradient [Pa/m], ``flux`` the lifted wall
        flow of the cells [m³/s] and ``load`` a momentum source's modal increment
        (:meth:`modal_load`, (n_free, N_c)). Every member of a junction takes its own offset
        and source; the junction shares the correction's pressure and conserves its flow, as
        the zeroth order's. ``correction`` binds the flux ends' laws without forcing.

        Parameters
        ----------
        eta : ndarray (N_n,)  [m]
        w : ndarray (n_free, N_c)  modal velocities [m/s]
        x : ndarray (N_s,)  states of the stateful ends [Pa]
        p_dir_mid, p_dir_new : ndarray (N_d,)
            Dirichlet pressures at t^{n+1/2} and t^{n+1} [Pa].
        d_flux : ndarray (N_f,)
            Data part of the flux ends' outflow offsets over the step [m³/s].

        Returns
        -------
        The pressures at t^{n+1/2} of every pressure unknown [Pa] (N_a + N_d), the cells'
        Q^{n+1/2} [m³/s], the flux ends' outward flows [m³/s] and the gradients [Pa/m].
        """
        k = self._kept
        src = src or {}
        q_off, s_node, e_cell = src.get("q"), src.get("s"), src.get("e")
        # Q* = Σ_i q*_i w_i of every cell (the same sums as einsum "ic,ic->c", into a kept buffer)
        qs = np.add.reduce(np.multiply(self.qstar, w, out=k.wq), axis=0, out=k.qs)
        # the cells' flow besides the state's own Q* and the pressure's −S G
        extra = None
        if e_cell is not None or "flux" in src or "load" in src:
            extra = np.zeros_like(qs)
            if e_cell is not None:
                extra -= self.S * e_cell
            if "flux" in src:
                extra += src["flux"]
            if "load" in src:
                extra += 0.5 * np.einsum("ic,ic->c", self.q_row, src["load"])
        vec = self._rhs_sums.x  # (the nodes' storage, the cells' flows)
        store = np.multiply(self.storage, eta, out=vec[: eta.size])
        if q_off is not None:
            store += self.storage / self.C * q_off
        if s_node is not None:
            store += self.W * s_node
        if extra is None:
            vec[eta.size :] = qs
        else:
            np.add(qs, extra, out=vec[eta.size :])
        # the nodes' storage and the cells' flows into the pressure unknowns: the sums of one
        # sparse product
        rhs = self._rhs_sums.apply_kept()
        A, B, e, c = self._states1 if correction else self._states
        if k.few is None:
            b = d_flux.copy()
            if k.stateful is not None:
                b[k.stateful] += c * x
            rhs[self.flux_rows] += b
        else:  # a few ends: in Python floats (the same operations; NumPy calls on one element cost more)
            b = [float(d_flux[i]) + (0.0 if j < 0 else float(c[j]) * float(x[j])) for i, _, _, j in k.few]
            for (_, row, _, _), bi in zip(k.few, b, strict=True):
                rhs[row] += bi
        na = self.num.n_active
        if self.num.n_dirichlet:
            rhs -= self.coupling @ p_dir_mid
            p = np.empty(na + self.num.n_dirichlet)
            p[:na] = self.lu.solve(rhs)
            p[na:] = p_dir_mid
        else:
            p = self.lu.solve(rhs)
        pn = p.take(self.num.pid, out=k.pn)
        # node j's and j + 1's difference is cell left[j]'s (right = left + 1: a vessel's nodes in turn)
        grad = np.subtract(pn[1:], pn[:-1], out=k.dp)[self.num.left]
        grad /= self.dz
        forcing = grad if e_cell is None else grad + e_cell
        q_mid = qs - self.S * grad
        if extra is not None:
            q_mid += extra
        w *= self.a
        w -= np.multiply(self.b, forcing, out=k.wq)
        if "load" in src:
            w += src["load"]
        eta += (pn - self.C * eta if q_off is None else pn - q_off - self.C * eta) / self.gamma
        if self._elastic_dir_any:
            nodes = self.dir_nodes[self.elastic_dir]
            given = p_dir_new[self.elastic_dir]
            if "q_new" in src:
                given = given - src["q_new"][nodes]
            eta[nodes] = given / self.C[nodes]
        if k.few is None:
            q_out = self._flux_Y * pn[self.flux_nodes] - b
            if k.stateful is not None:
                x *= A
                x += B * pn[self._stateful_nodes] + e
            return p, q_mid, q_out, grad
        Y = self._flux_Y
        q_out = np.array([float(Y[i]) * float(pn[node]) - bi for (i, _, node, _), bi in zip(k.few, b, strict=True)])
        for _, _, node, j in k.few:
            if j >= 0:
                x[j] = float(x[j]) * float(A[j]) + (float(B[j]) * float(pn[node]) + float(e[j]))
        return p, q_mid, q_out, grad

    @functools.cached_property
    def _kept(self):
        """The step's kept buffers (written with ``out=``: the same operations as plain
        expressions, without their allocations) and index choices."""
        num, n_free = self.num, self.a.shape[0]
        idx = self._stateful_idx
        state = {i: j for j, i in enumerate(self.stateful)}  # a flux end's state index
        contiguous = idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size))
        return SimpleNamespace(
            wq=np.empty((n_free, num.n_cells)),
            qs=np.empty(num.n_cells),
            pn=np.empty(num.n_nodes),
            dp=np.empty(max(num.n_nodes - 1, 0)),
            # the stateful ends' rows of b: a slice where they are consecutive (the outlets)
            stateful=(slice(int(idx[0]), int(idx[0]) + idx.size) if contiguous else idx) if idx.size else None,
            # up to FEW_ENDS flux ends on distinct rows: (end, its pressure row, its node, its
            # state's index or −1) each
            few=[
                (i, int(self.flux_rows[i]), int(self.flux_nodes[i]), state.get(i, -1))
                for i in range(len(self.flux_ends))
            ]
            if len(self.flux_ends) <= FEW_ENDS and np.unique(self.flux_rows).size == len(self.flux_ends)
            else None,
        )

    @functools.cached_property
    def _flux_Y(self) -> np.ndarray:
        return np.array([b.Y for _, _, b in self.flux_ends])

    @functools.cached_property
    def _states(self):
        return self.state_coefficients()

    @functools.cached_property
    def _states1(self):
        return self.state_coefficients(correction=True)

    # -- the periodic solve's systems -------------------------------------------------------
    def harmonic_systems(self, z: np.ndarray, sigma: np.ndarray | None = None):
        """The periodic solve's systems at the harmonics ``z`` (K,) at once, as a tree:
        the diagonal (K, N_a), each unknown's entry towards its tree parent (K, N_a), the
        couplings to the Dirichlet unknowns (K, N_a, N_d) applied by :meth:`coupling_rhs`,
        and a_z (K, N_n), σ (K, N_c) (``sigma``: the caller's own, when it has them,
        :func:`~pipeline.model.network_orbit.modal_sums`): :meth:`harmonic_rows`, each
        array as a (K, …) view."""
        diag, off, vals, a_z, sigma = self.harmonic_rows(z, None if sigma is None else np.asarray(sigma).T)
        return diag.T, off.T, vals.T, a_z.T, sigma.T

    def harmonic_rows(self, z: np.ndarray, sigma: np.ndarray | None = None):
        """:meth:`harmonic_systems` with the unknowns as the first axis (the tree's elimination
        works along it, :meth:`~pipeline.model.linalg.TreeSolver.solve_rows`): the diagonal
        and the entries towards the parents (N_a, K), the source values (n_src, K), a_z
        (N_n, K) and σ (N_c, K) (``sigma``: the caller's own, (N_c, K))."""
        z = np.asarray(z, dtype=complex)
        a_z = self.C[:, None] + self.gamma[:, None] * (z[None] - 1.0)
        if sigma is None:
            sigma = self.modal_sum(0.5 * self.q_row * self.b, 1.0 + z, z).T
        ends = np.broadcast_to(
            np.array([b.Y for _, _, b in self.flux_ends], dtype=complex)[:, None], (len(self.flux_ends), z.size)
        ).copy()
        for i in self.stateful:
            bnd = self.flux_ends[i][2]
            ends[i] -= bnd.c * bnd.B / (z - bnd.A)
        node = self.W[:, None] * (z[None] - 1.0) / (a_z * self.dt)
        cell = sigma / self.dz[:, None]
        vals = np.concatenate([node, cell, ends], axis=0)  # (n_src, K)
        diag = self._to_diag.apply(vals)
        off = -cell[self.tree_cell]
        return diag, off, vals, a_z, sigma

    def coupling_rhs(self, vals: np.ndarray, p_dir: np.ndarray) -> np.ndarray:
        """Σ_d A[:, d] P̂_d of the Dirichlet unknowns at K harmonics ((K, n_src), (K, N_d)) → (K, N_a)."""
        return self.coupling_rows(np.asarray(vals).T, np.asarray(p_dir).T).T

    def coupling_rows(self, vals: np.ndarray, p_dir: np.ndarray) -> np.ndarray:
        """:meth:`coupling_rhs` with the unknowns as the first axis ((n_src, K), (N_d, K)) → (N_a, K)."""
        out = np.zeros((self.num.n_active, vals.shape[1]), dtype=complex)
        if not self.num.n_dirichlet:
            return out
        coef = self._to_coupling.apply(vals)  # (n_coupling_terms, K)
        np.add.at(out, self._coup_rows, coef * p_dir[self._coup_cols])
        return out
