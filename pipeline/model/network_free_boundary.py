"""The free-boundary problem (4.17) on a network (``[model] formulation = "free-boundary"``
with ``[[vessel]]``): every vessel's free-boundary step (:mod:`~pipeline.model.free_boundary`),
coupled at the junctions by the junction laws of :mod:`~pipeline.model.junction`.

Each vessel is the single vessel's moving-domain problem on its own staggered grid (η and p̄
at its nodes, the mapped profile u(ξ) and Q at its cells, a tapered vessel's R, C0 and D0 per
node); the cells' solve of a step is the single vessel's (:meth:`FreeBoundary._cells`, the
same arithmetic per cell, all cells of the tree at once). What couples the vessels is the
corrector's Newton system on p̄: its unknowns are the network's pressure unknowns
(:class:`~pipeline.model.network.Numbering`: a junction's members share one), and the residual
of an unknown sums its member nodes' area change, V_k (A_k^{n+1} − A_k^n)/Δt, and the flows of
their cells, as the expansion's step does (:mod:`~pipeline.model.network_operator`):

* **Pressure continuous**: one p̄_J for every member; each member's wall follows its own
  midpoint law p̄_J (1 + η̄_k/R_k) = C0_k η̄_k + D0_k Δη_k/Δt, so their displacements differ.
* **Flow conserved**: Σ_k V_k (A_k^{n+1} − A_k^n)/Δt = Q̄_parent − Σ Q̄_daughters: the members'
  half end volumes are the junction's control volume; the flows through the members' end
  sections (the cell's flow less its half volume's storage) then balance at every level to
  round-off (``tests/test_network_free_boundary.py``).

The Jacobian is symmetric positive definite on the tree (the single vessel's tridiagonal one
where the network is one vessel), assembled on the expansion's pattern and factored by SuperLU
at every pass (a minimum-degree ordering: no fill on a tree, cost linear in the nodes).

``junction = "total-pressure"`` is refused here: the free boundary's momentum equation (4.17)
is the mapped heat equation, with no convective inertia (ρ v ∂_z v enters only the
ε-correction (4.26), which does not act back, p¹ = 0), so nothing in it carries the dynamic
pressure whose continuity a total-pressure law would state; its pressure is the static one,
continuous at a junction as in the expansion's zeroth order. The ε-correction itself is not
yet stepped on a network (refused with one line).

End conditions: the root's inlet and the leaves' outlets are the single vessel's, bound to the
step in the same way (Dirichlet pressures at the end nodes; flux ends' outflow Y p̄ − b with
b = c x + d and the state recurrence x' = A x + B p̄ + e).

The periodic start (``start = "periodic"``, with ``periodic_tolerance``) shoots on the whole
network's one-period map (:func:`~pipeline.model.shooting.shoot_periodic`) from the
expansion's periodic network orbit (zeroth order + δ-correction, mapped to the moving domain
as on one vessel); the state vector is η at every node, u at every cell's free radial nodes
and the stateful ends' states.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from .axial import AxialGrid
from .ends import WindkesselEnd
from .errors import ParameterError, SimulationError
from .free_boundary import FreeBoundary
from .junction import level_relation
from .network import NetworkProblem
from .network_operator import NetworkOperator
from .network_simulation import (
    NetworkResult,
    NetworkSimulation,
    VesselResult,
    network_probe_columns,
    network_verification,
    vessel_regime,
    worst_change,
)
from .observe import WINDKESSEL_COLUMN
from .problem import ModelOptions, Numerics
from .radial import radial_basis
from .shooting import ShootingReport, shoot_periodic
from .simulation import PERIODICITY_COLUMNS, cycle_change
from .threads import one_blas_thread

__all__ = ["NetworkFreeBoundary", "free_boundary_network"]

_min, _max = np.minimum.reduce, np.maximum.reduce


@dataclass
class _CellGrid:
    """What the single vessel's cells' solve reads of its axial grid, for all cells of the
    tree: Δz [m] and the cells' centres along their vessel [m] (error messages)."""

    dz: np.ndarray
    zc: np.ndarray


class _State:
    """The level the shooting reads and sets (:mod:`~pipeline.model.shooting`): η at the
    nodes [m], u at the cells' free radial nodes [m/s], the stateful ends' states [Pa]."""

    def __init__(self, eta: np.ndarray, vel: np.ndarray, ends: np.ndarray) -> None:
        self.eta, self.vel, self.ends = eta, vel, ends


class _ChainSolver:
    """The Newton system of a step on the network's pressure unknowns, by its tree's
    structure: the vessels' interior nodes form chains (one tridiagonal system for all of them,
    consecutive chains uncoupled), joined through the *boundary* unknowns (junctions and flux
    ends, a member node or several), each chain coupled to at most its vessel's inlet and
    outlet ones. One LAPACK tridiagonal solve with three right-hand sides (the residual, the
    inlet and the outlet couplings) eliminates every chain; the boundary unknowns' Schur
    complement is small and dense (about two per vessel) — SuperLU on the whole matrix where it
    is not (over :attr:`DENSE_MAX` of them). Where the network is one vessel between Dirichlet
    ends it is the single vessel's tridiagonal solve.

    The system is given at the nodes (:meth:`solve`): every node's residual and its diagonal
    term (dA/dp̄ and its cells' conductances, a flux end's Y), the cells' conductances; a
    pressure unknown's row is the sum of its member nodes'.

    Parameters
    ----------
    op : NetworkOperator
        The numbering (and the sparse pattern of the SuperLU path).
    """

    #: boundary unknowns up to which their Schur complement is solved dense
    DENSE_MAX = 256

    def __init__(self, op: NetworkOperator) -> None:
        self.op = op
        nb = op.num
        na = nb.n_active
        # the boundary unknowns: the junctions (a flux end's one node is its chain's end)
        is_b = np.zeros(na, dtype=bool)
        for g, members in zip(nb.group_pid, nb.groups, strict=True):
            is_b[int(g)] = len(members) > 1
        chain, bnd = np.nonzero(~is_b)[0], np.nonzero(is_b)[0]
        nch, nbd = chain.size, bnd.size
        self.nch, self.nbd = nch, nbd
        act = np.nonzero(nb.pid < na)[0]
        self.act, self.act_pid = act, nb.pid[act]
        node_of = np.empty(na, dtype=int)
        node_of[nb.pid[act]] = act
        self.chain_node = node_of[chain]  # a chain's unknown has one node
        pos = np.full(na, -1)
        pos[chain] = np.arange(nch)
        bpos = np.full(na + nb.n_dirichlet, nbd)  # nbd: no boundary unknown (a Dirichlet end)
        bpos[bnd] = np.arange(nbd)
        members = act[is_b[nb.pid[act]]]
        self.b_nodes, self.b_of = members, bpos[nb.pid[members]]
        pl, pr = nb.pid[nb.left], nb.pid[nb.right]
        tri = (pl < na) & (pr < na)
        tri &= ~is_b[np.minimum(pl, na - 1)] & ~is_b[np.minimum(pr, na - 1)]
        #: the cell between chain positions k and k + 1 (none where two vessels' chains meet)
        tri_cell = np.full(max(nch - 1, 0), -1)
        tri_cell[pos[pl[tri]]] = np.nonzero(tri)[0]
        assert np.all(pos[pr[tri]] == pos[pl[tri]] + 1)
        self.tri_at, self.tri_cell = np.nonzero(tri_cell >= 0)[0], tri_cell[tri_cell >= 0]
        self.first_cell, self.last_cell = nb.cell_start[:-1], nb.cell_start[1:] - 1
        b_in, b_out = bpos[nb.pid[nb.node_start[:-1]]], bpos[nb.pid[nb.node_start[1:] - 1]]
        self.in_on, self.out_on = b_in < nbd, b_out < nbd
        # every vessel's first and last chain position, and the vessel of every chain position
        V = len(nb.cells)
        node_vessel = np.repeat(np.arange(V), nb.cells + 1)
        vessel_of = node_vessel[self.chain_node]
        self.cf = np.array([int(np.min(np.nonzero(vessel_of == v)[0])) for v in range(V)], dtype=int)
        self.cl = np.array([int(np.max(np.nonzero(vessel_of == v)[0])) for v in range(V)], dtype=int)
        self.b_in_chain, self.b_out_chain = b_in[vessel_of], b_out[vessel_of]
        # only the vessels whose inlet (outlet) is a boundary unknown couple to one: their end
        # cells, end chain positions and unknowns; the couplings of vessels with both
        self.v_in, self.v_out = np.nonzero(self.in_on)[0], np.nonzero(self.out_on)[0]
        self.in_cell, self.out_cell = self.first_cell[self.v_in], self.last_cell[self.v_out]
        self.cf_in, self.cl_out = self.cf[self.v_in], self.cl[self.v_out]
        both = self.in_on & self.out_on
        self.both_in, self.both_out = both[self.v_in], both[self.v_out]  # of v_in's and v_out's rows
        self.any_both = bool(np.any(both))
        bi, bo = b_in[self.v_in], b_out[self.v_out]
        # the Schur complement's entries (flattened nbd²) of the couplings: inlet–inlet, inlet–outlet
        # and outlet–inlet of the vessels with both, outlet–outlet; the residual's of the inlets, outlets
        cross = [(b_in * nbd + b_out)[both], (b_out * nbd + b_in)[both]]
        self.s_idx = np.concatenate([bi * nbd + bi, *cross, bo * nbd + bo])
        self.r_idx = np.concatenate([bi, bo])
        # the tridiagonal system's off-diagonal: −cond of the cell between chain positions k and
        # k + 1, 0 (the slot after the cells) where two vessels' chains meet
        self.off_cell = np.full(max(nch - 1, 0), nb.n_cells)
        self.off_cell[self.tri_at] = self.tri_cell
        self._neg = np.zeros(nb.n_cells + 1)  # −cond and that 0
        self._cols = np.zeros((nch, 3), order="F")  # the right-hand sides (columns 1, 2 zero off the end cells)
        self.dense = nbd <= self.DENSE_MAX

    def solve(self, res: np.ndarray, diag: np.ndarray, cond: np.ndarray, sparse_terms=None) -> np.ndarray:
        """The Newton update at every node (the same for a pressure unknown's members, 0 at a
        Dirichlet end) of J Δp = −res, from the nodes' residuals ``res`` and diagonal terms
        ``diag`` and the cells' conductances ``cond``; ``sparse_terms`` (the operator's
        sources) builds the SuperLU path's matrix."""
        out = np.zeros(res.size)
        nch, nbd = self.nch, self.nbd
        if not self.dense:
            assert sparse_terms is not None
            rhs = np.bincount(self.act_pid, -res[self.act], minlength=self.op.num.n_active)
            dpu = spla.splu(self.op._active(sparse_terms), permc_spec="MMD_AT_PLUS_A").solve(rhs)
            out[self.act] = dpu[self.act_pid]
            return out
        neg = self._neg
        np.negative(cond, out=neg[:-1])
        cols = self._cols
        np.negative(res[self.chain_node], out=cols[:, 0])
        cols[self.cf_in, 1] = neg[self.in_cell]
        cols[self.cl_out, 2] = neg[self.out_cell]
        dc = diag[self.chain_node]
        if nch > 1:
            off = neg[self.off_cell]
            _, _, _, x, info = lapack.dgtsv(off, dc, off, cols)
            if info != 0:
                raise np.linalg.LinAlgError(f"singular chain (info {info})")
        else:  # one interior node (two cells between Dirichlet ends): LAPACK refuses n = 1 here
            x = cols / dc[:, None]
        if not nbd:
            out[self.chain_node] = x[:, 0]
            return out
        if nbd == 1:  # one junction: its Schur complement and residual are scalars
            y = np.array((self._one_junction(x, res, diag, cond), 0.0))
            out[self.chain_node] = x[:, 0] - x[:, 1] * y[self.b_in_chain] - x[:, 2] * y[self.b_out_chain]
            out[self.b_nodes] = y[0]
            return out
        # the boundary unknowns' Schur complement
        xf, xl = x[self.cf_in], x[self.cl_out]
        c_in, c_out = cond[self.in_cell], cond[self.out_cell]
        w_in, w_out = c_in[:, None] * xf, c_out[:, None] * xl
        blocks = [w_in[:, 1], w_out[:, 2]]
        if self.any_both:
            blocks[1:1] = [w_in[self.both_in, 2], w_out[self.both_out, 1]]
        S = np.bincount(self.s_idx, np.concatenate(blocks), minlength=nbd * nbd).reshape(nbd, nbd)
        S.flat[:: nbd + 1] += np.bincount(self.b_of, diag[self.b_nodes], minlength=nbd)
        rb = np.bincount(self.b_of, -res[self.b_nodes], minlength=nbd)
        rb += np.bincount(self.r_idx, np.concatenate([w_in[:, 0], w_out[:, 0]]), minlength=nbd)
        y = np.zeros(nbd + 1)  # index nbd: no boundary unknown (a Dirichlet end or none), 0
        if nbd == 1:
            y[0] = rb[0] / S[0, 0]
        else:  # the Schur complement of an SPD matrix is SPD: Cholesky (LAPACK directly: small)
            _, y[:nbd], info = lapack.dposv(S, rb)
            if info != 0:
                raise np.linalg.LinAlgError(f"singular junctions' system (info {info})")
        out[self.chain_node] = x[:, 0] - x[:, 1] * y[self.b_in_chain] - x[:, 2] * y[self.b_out_chain]
        out[self.b_nodes] = y[self.b_of]
        return out

    def _one_junction(self, x: np.ndarray, res: np.ndarray, diag: np.ndarray, cond: np.ndarray) -> float:
        """The update of the one boundary unknown (:meth:`solve`'s Schur complement, a scalar),
        summed in the order of its general path (no vessel has both ends at one junction)."""
        xf, xl = x[self.cf_in].tolist(), x[self.cl_out].tolist()
        c_in, c_out = cond[self.in_cell].tolist(), cond[self.out_cell].tolist()
        s = r = d = t = 0.0
        for c, row in zip(c_in, xf, strict=True):
            s += c * row[1]
        for c, row in zip(c_out, xl, strict=True):
            s += c * row[2]
        for v in diag[self.b_nodes].tolist():
            d += v
        for v in res[self.b_nodes].tolist():
            r -= v
        for c, row in zip(c_in, xf, strict=True):
            t += c * row[0]
        for c, row in zip(c_out, xl, strict=True):
            t += c * row[0]
        return (r + t) / (s + d)


class NetworkFreeBoundary:
    """The free-boundary problem (4.17) on a tree of vessels (module docstring); the
    interface of :class:`~pipeline.model.network_simulation.NetworkSimulation` (``run``).

    Parameters
    ----------
    problem : NetworkProblem
    numerics : Numerics
        Shared by every vessel (``radial_basis = "spectral"``); ``start = "periodic"`` needs
        ``periodic_tolerance`` (the shooting's).
    cells : dict of str -> int
        Axial cells of every vessel (even).
    options : ModelOptions
        ``formulation = "free-boundary"``, no corrections.
    """

    tolerance = FreeBoundary.tolerance
    max_iterations = FreeBoundary.max_iterations
    geometry_tolerance = FreeBoundary.geometry_tolerance
    max_geometry_passes = FreeBoundary.max_geometry_passes

    # the single vessel's per-cell and per-node arithmetic, bound to this class: the cells'
    # solve at a geometry (with Δz per cell) and the midpoint law's constants (R, C0, D0 per node)
    # (typed Any: they are FreeBoundary's functions, called with this class's instances)
    _cells: Any = FreeBoundary._cells
    _cell_solve: Any = FreeBoundary._cell_solve
    _law_constants: Any = FreeBoundary._law_constants
    _geometry_passes: Any = FreeBoundary._geometry_passes
    _convective_source: Any = FreeBoundary._convective_source
    _linearised_law: Any = FreeBoundary._linearised_law
    # a step's snapshot and the replay of the shooting's last period (``FreeBoundary.replay``)
    _stepped = tuple(k for k in FreeBoundary._stepped if k not in ("_ends_now", "_gq", "_eps_src"))
    snapshot: Any = FreeBoundary.snapshot
    restore: Any = FreeBoundary.restore
    replay: Any = FreeBoundary.replay
    _next_level: Any = FreeBoundary._next_level

    def __init__(
        self, problem: NetworkProblem, numerics: Numerics, cells: dict[str, int], options: ModelOptions | None = None
    ) -> None:
        numerics.validate()
        options = options or ModelOptions(corrections=(), formulation="free-boundary")
        if options.formulation != "free-boundary":
            raise ParameterError("model.formulation", options.formulation, '"free-boundary" for this class')
        if options.corrections not in ((), ("epsilon",)):
            raise ParameterError(
                "model.corrections",
                list(options.corrections),
                '[] or ["epsilon"] with formulation = "free-boundary" on a network ("epsilon-paper", (4.26), has no '
                "correction pressure, so its flow cannot be conserved at a junction)",
            )
        if options.scheme != "second-order":
            raise ParameterError("model.scheme", options.scheme, '"second-order" (the free boundary\'s midpoint)')
        if numerics.radial_basis != "spectral":
            raise ParameterError("numerics.radial_basis", numerics.radial_basis, '"spectral" with the free boundary')
        if problem.fluid.viscosity_pa_s <= 0:
            raise ParameterError(
                "fluid.viscosity_pa_s", problem.fluid.viscosity_pa_s, "a viscous fluid (> 0) with the free boundary"
            )
        if problem.junction != "pressure":
            raise ParameterError(
                "network.junction",
                problem.junction,
                '"pressure" with formulation = "free-boundary" (its momentum equation (4.17) carries no convective '
                "inertia, so no dynamic pressure: its junction pressure is the static one; its epsilon-correction's "
                "total-pressure junction is not built)",
            )
        if numerics.start == "periodic" and numerics.periodic_tolerance is None:
            raise ParameterError(
                "start",
                "periodic",
                "a periodic_tolerance with formulation = free-boundary (its periodic state is found by shooting "
                "from the expansion's orbit, to that tolerance), or start = rest",
            )
        for e in problem.ends:
            e.check_covers(numerics.duration_s)
        self.problem, self.numerics, self.options = problem, numerics, options
        self.cells = {s.name: int(cells[s.name]) for s in problem.segments}
        self.dt = dt = numerics.time_step_s
        self.op = op = NetworkOperator(problem, self.cells, numerics.radial_nodes, "spectral", dt)
        nb = op.num
        fl = problem.fluid
        self.rho, self.mu = fl.density_kg_m3, fl.viscosity_pa_s
        self.rho_dt = self.rho / dt
        self.deformed = options.pressure_law == "deformed"
        # the nodes' wall (R, C0, D0 per node: a taper's), the law's constants
        self.R, self.C0, self.D0 = op.R_node, op.C, op.D
        self.gam = 0.5 * self.C0 + self.D0 / dt
        self._two_R = 2.0 * self.R
        self._num_slope = (self.gam - 0.5 * self.C0) / self.R
        self.left, self.right = nb.left, nb.right
        self.R_cell = 0.5 * (self.R[self.left] + self.R[self.right])
        lengths = [s.vessel.length_m for s in problem.segments]
        zc = np.concatenate([(np.arange(k) + 0.5) * ln / k for ln, k in zip(lengths, nb.cells, strict=True)])
        self.axial = _CellGrid(op.dz, zc)
        self.vol = op.vol
        self._k_area = op.vol * (math.pi / dt)
        # the unit radial basis and the cells' eigenbasis (as on one vessel)
        self.unit = unit = radial_basis("spectral", 1.0, numerics.radial_nodes, True).rescaled(1.0)
        nf = unit.n_free
        self.Mh = Mh = unit.mass_full_matrix[:nf, :nf]
        Kh = unit.stiff_full_matrix[:nf, :nf]
        self.mh = unit.load.copy()
        Sh = Mh + unit.transport_full_matrix()[:nf, :nf]
        li = np.linalg.inv(np.linalg.cholesky(Mh))
        lam, q = np.linalg.eigh(li @ Kh @ li.T)
        self.V = li.T @ q
        self.VT = np.ascontiguousarray(self.V.T)
        self.lam = lam
        self.mu_hat = self.VT @ self.mh
        self.VTM = self.VT @ Mh
        self.Shat = self.VT @ Sh @ self.V
        self.shat_norm = float(np.linalg.norm(self.Shat, 2))
        self.lam_col, self.mu_col = self.lam[:, None], self.mu_hat[:, None]
        self.xi = unit.r.copy()
        self._correction_operators(unit, nb)
        self._block_signs = {m: np.array([1.0] * (m + 1) + [-1.0])[:, None] for m in (1, 2)}
        # the pressure unknowns: the nodes that have an active one, the flux and Dirichlet ends
        self._act = np.nonzero(nb.pid < nb.n_active)[0]
        self.flux_nodes = op.flux_nodes
        self.flux_rows = op.flux_rows
        self.Y = np.array([b.Y for _, _, b in op.flux_ends], dtype=float)
        self.dir_nodes = op.dir_nodes
        self._stateful = np.array(op.stateful, dtype=int)
        self._A, self._B, self._e, self._c = op.state_coefficients()
        self._stateful_nodes = self.flux_nodes[self._stateful] if self._stateful.size else self._stateful
        self._tree = _ChainSolver(op)
        self._linear_law = (np.ones(nb.n_nodes), self.gam.copy())  # (``FreeBoundary._law_constants``)
        # the state: η, u at the free radial nodes of every cell, the stateful ends' states
        self.n = 0
        self.state0 = _State(np.zeros(nb.n_nodes), np.zeros((nf, nb.n_cells), order="F"), op.initial_states())
        #: what the shooting reads of the ends: every entry of ``state0.ends`` is a state
        self.system = SimpleNamespace(state_coef=(True,) * len(op.stateful))
        #: the consistent ε-correction (η¹, p¹, v¹ on the zeroth order's domain; "epsilon")
        self.epsilon = self.consistent = options.corrections == ("epsilon",)
        #: v_z¹ at the free radial nodes of every cell [m/s] (None without the correction)
        self.v10: Any = np.zeros((nf, nb.n_cells), order="F") if self.epsilon else None
        self.state10 = _State(np.zeros(nb.n_nodes), np.zeros(0), op.initial_states(True))  # η¹, (v¹: v10), x¹
        self._A1, self._B1, self._e1, self._c1 = op.state_coefficients(True)
        #: Vᵀ (a · convective load) of the ε-correction at the last two levels
        self._eps_loads: list[np.ndarray] = []
        self._p_steps: list[np.ndarray] = []
        self._a_before: np.ndarray | None = None
        self._what: tuple = (None, None, None, None, None)
        self._prev_cells: Any = None
        self._rest_cells: tuple | None = None
        self._scale_p = 1e-9 * float(np.max(self.C0 * self.R))
        self._den_min = math.inf
        self._scale_deta = 1e-12 * float(np.max(self.R))
        self.last_step: dict = {}
        self.iterations: list[int] = []
        self.corrections: list[int] = []
        self.shooting: ShootingReport | None = None
        self._replay: list | None = None
        if numerics.start == "periodic":
            self.start_periodic()

    def _correction_operators(self, unit, nb) -> None:
        """What the ε-correction's convective load needs (:meth:`FreeBoundary.__init__`'s):
        ∂_ξ from the free values, (1/ξ)∫₀^ξ (zero on the axis), ρ Vᵀ M of a load at all nodes;
        ∂/∂z at the cells within each vessel (:meth:`~pipeline.model.axial.AxialGrid.cell_derivative`,
        one-sided at its two end cells, as the expansion's network: the profile is not
        continuous through a junction, where the section changes), as the transpose of the
        block-diagonal matrix D of u ↦ u D; the cells' ΔR of a taper [m] (a_z = (Δη + ΔR)/Δz);
        every Dirichlet end's two nearest cells (its dynamic pressure)."""
        nf = unit.n_free
        eye = np.eye(unit.n_nodes)
        self._grad_free = np.ascontiguousarray(unit.gradient_nodes(eye)[:, :nf])
        self.xi_col = self.xi[:, None]
        self._minus_xi_col = -self.xi_col
        cum = unit.cumulative_r_integral(eye)
        cum[1:] /= self.xi[1:, None]
        cum[0] = 0.0
        self._cumulative_over_xi = cum
        self._rho_vtmf = self.rho * (self.VT @ unit.mass_full_matrix[:nf, :])
        blocks = [
            AxialGrid(s.vessel.length_m, int(k)).cell_derivative(np.eye(int(k)))
            for s, k in zip(self.problem.segments, nb.cells, strict=True)
        ]
        self._dz_t = sp.csr_matrix(sp.block_diag(blocks).T)
        # its rows' nonzero terms as padded gathers, in the matrix's order (``_cell_derivative``)
        d = self._dz_t
        rows = [np.nonzero(d.data[d.indptr[i] : d.indptr[i + 1]])[0] + d.indptr[i] for i in range(d.shape[0])]
        width = max((r.size for r in rows), default=0)
        self._dz_cols = np.zeros((width, d.shape[0]), dtype=int)
        self._dz_vals = np.zeros((width, d.shape[0]))
        for i, at in enumerate(rows):
            self._dz_cols[: at.size, i] = d.indices[at]
            self._dz_vals[: at.size, i] = d.data[at]
        self._dR_cell = self.R[self.right] - self.R[self.left]
        near = []
        for node in self.op.dir_nodes.tolist():
            v = int(np.searchsorted(nb.node_start, node, side="right")) - 1
            cs = nb.vessel_cells(v)
            near.append((cs.start, cs.start + 1) if node == nb.node_start[v] else (cs.stop - 1, cs.stop - 2))
        self._dir_cells = np.array(near, dtype=int).reshape(-1, 2).T

    def _convective_load(self, eta: np.ndarray, a: np.ndarray, u_free: np.ndarray) -> np.ndarray:
        """Vᵀ of a ∫ ξ f φ_i dξ, f = −ρ (v_r ∂_r v + v ∂_z v), at every cell [Pa m] (free rows;
        :meth:`FreeBoundary._convective_load`), ``a`` the cells' radius [m], ∂_z within each vessel."""
        ratio = eta[self.right] - eta[self.left]
        ratio += self._dR_cell
        ratio /= a * self.axial.dz  # a_z / a
        return self._convective_source(a, ratio, u_free, self._cell_derivative(u_free))

    def _cell_derivative(self, u: np.ndarray) -> np.ndarray:
        """∂u/∂z at the cells within each vessel (n_free, N_c): ``u`` times the block-diagonal
        derivative D, row by row of Dᵀ as its sparse product sums them (its nonzero terms in
        its order: the zeros it stores and the padding add nothing), without the sparse
        product's per-call cost."""
        out = self._dz_vals[0] * u[:, self._dz_cols[0]]
        for vals, cols in zip(self._dz_vals[1:], self._dz_cols[1:], strict=True):
            out += vals * u[:, cols]
        return out

    def _dynamic_end_pressure(self, u: np.ndarray) -> np.ndarray:
        """−ρ⟨v_z²⟩/2 at every Dirichlet end [Pa] (N_d,) of the free values ``u`` (n_free, N_c)
        (:meth:`FreeBoundary._dynamic_end_pressure`: the profile extrapolated to the end node
        from its vessel's two nearest cells)."""
        c0, c1 = self._dir_cells
        ends = 1.5 * u[:, c0] - 0.5 * u[:, c1]
        return -self.rho * np.sum(ends * (self.Mh @ ends), axis=0)

    # -- geometry, law, ends -------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.n * self.dt

    def cell_radius(self, eta: np.ndarray) -> np.ndarray:
        """a at the cells [m]: the mean of their two nodes' R + η (last axis = nodes)."""
        return self.R_cell + 0.5 * (eta[..., self.left] + eta[..., self.right])

    def flow(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q = 2π a² mᵀu of every cell [m³/s] (u: free values (…, n_free, N_c))."""
        a = self.cell_radius(eta)
        return 2.0 * math.pi * a * a * np.einsum("i,...ic->...c", self.mh, u)

    def level_pressure(self, eta: np.ndarray, eta_t: np.ndarray) -> np.ndarray:
        """p − p_ref from the law at every node of a level [Pa] (last axis = nodes)."""
        p = self.C0 * eta + self.D0 * eta_t
        return p / (1.0 + eta / self.R) if self.deformed else p

    def boundary(self, ks) -> np.ndarray:
        """The Dirichlet ends' pressures at the step indices ``ks`` [Pa] (len(ks), N_d)."""
        return self.op.dirichlet_pressures(np.asarray(ks) * self.dt)

    def step_offsets(self, ks, correction: bool = False) -> np.ndarray:
        """d of the flux ends' outflow offsets between the levels ``ks`` [m³/s] (len(ks) − 1, N_f)."""
        return self.op.flux_offsets(np.asarray(ks) * self.dt, correction)

    def _conductances(self, cond: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flows' part of the Newton matrix: the cells' conductances themselves (the tree's
        matrix is assembled from them, :meth:`_newton`) and their and the flux ends' part of
        every node's diagonal."""
        jac_node = np.zeros(self.op.num.n_nodes)
        jac_node[self.left] += cond
        jac_node[self.right] += cond
        jac_node[self.flux_nodes] += self.Y
        return cond, jac_node

    def _end_eta(self, node: int, p_mid: float, p_new: float, eta_n: float) -> float:
        """η^{n+1} at a Dirichlet end node [m] (:meth:`FreeBoundary._end_eta` with the node's wall)."""
        R, c0, d0, gam = float(self.R[node]), float(self.C0[node]), float(self.D0[node]), float(self.gam[node])
        if d0 == 0.0:
            if not self.deformed:
                return p_new / c0
            den = c0 * R - p_new
            if den <= 0:
                raise SimulationError(
                    f"the end pressure {p_new:.6g} Pa reaches C0 R = {c0 * R:.6g} Pa at t = {self.t:.6g} s: the "
                    "deformed wall law has no displacement there"
                )
            return p_new * R / den
        if not self.deformed:
            return eta_n + (p_mid - c0 * eta_n) / gam
        den = gam - p_mid / (2.0 * R)
        if den <= 0:
            raise self._no_displacement(p_mid, "at an end")
        return eta_n + (p_mid * (1.0 + eta_n / R) - c0 * eta_n) / den

    def _no_displacement(self, p_pa: float, where: str) -> SimulationError:
        return SimulationError(
            f"the wall law has no displacement for p - p_ref = {p_pa:.6g} Pa {where}, t = {self.t:.6g} s (the "
            "deformed law p (1 + eta/R) = C0 eta + D0 deta/dt has none beyond 2 R (C0/2 + D0/dt) over a step): "
            "the wall ruptures; lower the pressures"
        )

    # -- the state -----------------------------------------------------------------------------
    def set_state(self, eta_m: np.ndarray, vz_cells_m_s: np.ndarray, end_states=None, memory=None) -> None:
        """Start from a given state: η at the nodes [m], u at the free (or all) mapped radial
        nodes of every cell [m/s], the stateful ends' states; ``memory`` (:meth:`memory`)
        what the steps before left (:meth:`FreeBoundary.set_state`)."""
        self._replay = None
        st = self.state0
        st.eta = np.array(eta_m, dtype=float)
        nf = self.unit.n_free
        st.vel = np.asfortranarray(np.asarray(vz_cells_m_s, dtype=float)[:nf].copy())
        if end_states is not None:
            st.ends = np.array(end_states, dtype=float)
        self._what = (None, None, None, None, None)
        self._eps_loads = []
        if memory is None:  # the first iterate of p̄: the level's pressure
            self._p_steps = [self._level_pressures(st.eta[None], st.vel[None], st.ends[None], self.n)[0]]
            self._a_before = self._prev_cells = None
        else:
            self._p_steps, self._a_before, self._prev_cells, before = memory
            if self.epsilon and before is not None:  # Adams–Bashforth's source at the level before
                self._eps_loads = [before, self._convective_load(st.eta, self.cell_radius(st.eta), st.vel)]

    def memory(self) -> tuple:
        """What the last steps leave for the next (:meth:`set_state`)."""
        before = self._eps_loads[-2] if len(self._eps_loads) == 2 else None
        return (list(self._p_steps), self._a_before, self._prev_cells, before)

    def level_pressures(self, eta: np.ndarray, vel: np.ndarray, ends: np.ndarray, k: int) -> np.ndarray:
        """p at every node [Pa] (L, N_n) of L states at the step index k, η (L, N_n) [m], u at
        the free radial nodes (L, n_free, N_c) [m/s] and end states (L, N_s) [Pa]: what
        :meth:`set_state` takes as the first iterate of p̄ without ``memory``, for many states
        at once (:meth:`FreeBoundary.level_pressures`)."""
        return self.levels(np.full(len(eta), k), eta, self.flow(eta, vel), ends)[0]

    def _level_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """The cells' radius [m] and the coordinates Vᵀ M (a u) of u (and of v_z¹ with the
        ε-correction) of the current level (n_free, 1 or 2, N_c)."""
        hat, vel, a, eta, v10 = self._what
        st = self.state0
        if hat is not None and vel is st.vel and eta is st.eta and v10 is self.v10:
            return a, hat
        a = self.cell_radius(st.eta)
        if not self.epsilon:
            return a, (self.VTM @ (st.vel * a))[:, None, :]
        hat = np.empty((self.unit.n_free, 2, a.size))
        hat[:, 0] = self.VTM @ (st.vel * a)
        hat[:, 1] = self.VTM @ (self.v10 * a)
        return a, hat

    # -- one step ------------------------------------------------------------------------------
    def step(self, p_old: np.ndarray, p_new: np.ndarray, d: np.ndarray) -> None:
        """One step n → n+1 of every vessel, coupled at the junctions (the single vessel's
        :meth:`FreeBoundary.step`: a predictor pass with the last step's cells, the cells at
        the predicted geometry and Newton's method on the network's pressure unknowns,
        repeated from the geometry that produced while the predicted one was off it), with
        one BLAS thread (:mod:`~pipeline.model.threads`: its products are small matrices into
        many cells, where OpenBLAS's threads cost more than they give).

        Parameters
        ----------
        p_old, p_new : ndarray (N_d,)
            The Dirichlet ends' pressures at t^n and t^{n+1} [Pa].
        d : ndarray (N_f,)
            The data part of the flux ends' outflow offsets over the step [m³/s].
        """
        self._replay = None
        with one_blas_thread():
            self._step(p_old, p_new, d)

    def _step(self, p_old: np.ndarray, p_new: np.ndarray, d: np.ndarray) -> None:
        """:meth:`step` itself."""
        st = self.state0
        eta_n = st.eta
        a_n, hat = self._level_geometry()
        law = self._law_constants(eta_n)
        two_a = self._two_R + 2.0 * eta_n
        b = np.array(d, dtype=float)
        if self._stateful.size:
            b[self._stateful] += self._c * st.ends
        ps = self._p_steps
        p = 2.0 * ps[-1] - ps[-2] if len(ps) == 2 else (ps[-1].copy() if ps else np.zeros(eta_n.size))
        end_eta = []
        for i, node in enumerate(self.dir_nodes.tolist()):
            p[node] = pm = 0.5 * (float(p_old[i]) + float(p_new[i]))
            end_eta.append((node, self._end_eta(node, pm, float(p_new[i]), float(eta_n[node]))))
        self._scale_p = max(self._scale_p, float(_max(np.abs(p))))
        # the ε-correction's source at the midpoint by Adams–Bashforth (explicit: it needs η^{n+1})
        load = None
        if self.epsilon:
            loads = self._eps_loads or [self._convective_load(eta_n, a_n, st.vel)]
            load = 1.5 * loads[-1] - 0.5 * loads[-2] if len(loads) == 2 else loads[-1]
        p, de, eta_new, cells = self._geometry_passes(p, a_n, eta_n, hat, two_a, law, b, end_eta, load)
        if self.deformed and self._den_min <= 0.0:
            j = int(np.argmin(self.gam - p / (2.0 * self.R)))
            raise self._no_displacement(float(p[j]), f"at node {j}")
        a_new = self.cell_radius(eta_new)
        if _min(a_new) <= 0:
            j = int(np.argmin(a_new))
            raise SimulationError(
                f"the wall collapsed (R + eta <= 0) at z = {self.axial.zc[j]:.4g} m of its vessel, "
                f"t = {self.t + self.dt:.6g} s"
            )
        dp = p[self.right] - p[self.left]
        hat_new = cells.x[:, : hat.shape[1]].copy()  # X0 and the ε-correction's ŵ¹
        hat_new[:, 0] -= (dp / self.axial.dz) * cells.x1
        self.last_step = {"p_mid_pa": p, "cells": cells, "dp": dp, "offsets_m3_s": b}
        u_new = np.asfortranarray(self.V @ hat_new[:, 0]) / a_new
        if self.epsilon:  # its pressure and displacement at the zeroth order's cells and law
            p1, eta1_new = self._correction_step(cells, hat, p, eta_n, eta_new, a_new, u_new, p_new)
            hat_new[:, 1] -= ((p1[self.right] - p1[self.left]) / self.axial.dz) * cells.x1
            self.v10 = np.asfortranarray(self.V @ hat_new[:, 1]) / a_new
            self._eps_loads = [*self._eps_loads[-1:], self._convective_load(eta_new, a_new, u_new)]
            if self._stateful.size:  # the correction's ends, unforced
                e10 = self.state10
                e10.ends = self._A1 * e10.ends + self._B1 * p1[self._stateful_nodes] + self._e1
            self.state10.eta = eta1_new
        if self._stateful.size:
            st.ends = self._A * st.ends + self._B * p[self._stateful_nodes] + self._e
        st.eta = eta_new
        st.vel = u_new
        self._what = (hat_new, u_new, a_new, eta_new, self.v10)
        self._a_before = a_n
        self._p_steps = [*self._p_steps[-1:], p]
        self.n += 1

    def step_mid_flows(self) -> np.ndarray:
        """The cells' flows Q̄ at the midpoint of the last step [m³/s] (N_c,) (the zeroth order's)."""
        s = self.last_step
        return s["cells"].q0 - s["cells"].cond * s["dp"]

    def _correction_step(self, cells, hat, p0, eta_n, eta_new, a_new, u_new, p_new) -> tuple[np.ndarray, np.ndarray]:
        """p̄¹ [Pa] at the midpoint and η¹ⁿ⁺¹ [m] of the consistent ε-correction over the step
        the zeroth order just took, at every node (:meth:`FreeBoundary._correction_step` on the
        network, ``docs/model.md``): the zeroth order's step linearised in (η¹, p¹, v¹) at its
        own cells and law,

            Δη¹ = (p̄¹ f̄ + η¹ⁿ (p̄⁰/R − C0))/den,      (every node's midpoint law, linearised)
            Σ_members k (2 a^{n+1} Δη¹ + 2 η¹ⁿ Δη⁰) + Q̄¹_out − Q̄¹_in = 0,   Q̄¹_e = q¹_e − cond_e Δp̄¹_e,

        summed over a pressure unknown's member nodes as the zeroth order's Newton rows: one p̄¹
        at a junction (pressure continuous) and its members' half volumes its control volume
        (flow conserved), the flux ends' outflow Y p̄¹ − c x¹ (no data: Q¹ = 0 at a flow end),
        p̄¹ = 0 at a Dirichlet end (−ρ⟨v⁰²⟩/2 with ``epsilon_boundary = "total"``). It is
        linear: one solve of the zeroth order's tree matrix (:class:`_ChainSolver`), no iteration."""
        R, c0, d0 = self.R, self.C0, self.D0
        k = self._k_area
        e1 = self.state10.eta
        den, fbar, c1, de0, grow = self._linearised_law(p0, eta_n, eta_new)
        q1 = (math.pi * cells.abar) * (self.mu_hat @ (hat[:, 1] + cells.x[:, 1]))
        y, fn, left, right = self.Y, self.flux_nodes, self.left, self.right
        b1 = np.zeros(y.size)  # the homogeneous ends' offsets: only a Windkessel's state
        if self._stateful.size:
            b1[self._stateful] = self._c1 * self.state10.ends
        p1 = np.zeros_like(p0)
        dyn_mid = dyn_new = None
        if self.dir_nodes.size and self.options.epsilon_boundary == "total":
            dyn_old, dyn_new = self._dynamic_end_pressure(self.state0.vel), self._dynamic_end_pressure(u_new)
            dyn_mid = 0.5 * (dyn_old + dyn_new)
            p1[self.dir_nodes] = dyn_mid
        cond = cells.cond
        e1c1 = e1 * c1
        if dyn_mid is None:  # p̄¹ = 0 everywhere: the residual at p̄¹ = 0 without its zero terms
            res = grow * e1c1 / den + 2.0 * k * e1 * de0
            res[left] += q1
            res[right] -= q1
            if y.size:
                res[fn] -= b1
        else:
            res = grow * (p1 * fbar + e1c1) / den + 2.0 * k * e1 * de0
            dq = q1 - cond * (p1[right] - p1[left])
            res[left] += dq
            res[right] -= dq
            if y.size:
                res[fn] += y * p1[fn] - b1
        store = grow * fbar / den  # the area change's part of the diagonal
        diag = store.copy()
        diag[left] += cond
        diag[right] += cond
        diag[fn] += y
        sparse = None if self._tree.dense else self.op._sources(store, cond, y)
        try:
            p1 += self._tree.solve(res, diag, cond, sparse)
        except (RuntimeError, np.linalg.LinAlgError) as exc:
            raise SimulationError(
                f"the epsilon-correction's matrix is singular at t = {self.t + self.dt:.6g} s ({exc})"
            ) from None
        eta1 = e1 + (p1 * fbar + e1c1) / den
        for i, node in enumerate(self.dir_nodes.tolist()):
            if d0[node] == 0.0:  # the law at t^{n+1}, as the zeroth order's end (``_end_eta``)
                p1_new = 0.0 if dyn_new is None else float(dyn_new[i])
                if self.deformed:
                    eta1[node] = p1_new * (1.0 + eta_new[node] / R[node]) / (c0[node] - float(p_new[i]) / R[node])
                else:
                    eta1[node] = p1_new / c0[node]
        self.last_step["p1_mid_pa"] = p1
        self.last_step["q1_mid_m3_s"] = q1 - cond * (p1[right] - p1[left])
        self.last_step["offsets1_m3_s"] = b1
        return p1, eta1

    def _newton(self, p, two_a, law, q0, cond, b, jac, passes=None):
        """p̄ at the nodes from the nodal relations at the cells' geometry (the law solved for
        Δη(p̄), the area change, the cells' flows Q̄ = q0 − cond Δp̄, the flux ends' Y p̄ − b),
        summed over each pressure unknown's member nodes: Newton's method on the tree's
        SPD Jacobian (conductances ``jac``), from the iterate ``p`` [Pa] (updated in place),
        to the tolerance or (``passes``) that many passes (:meth:`FreeBoundary._newton`).
        Returns p̄ [Pa], Δη [m] (Dirichlet end nodes not set) and the passes."""
        f0, c0e, num, s2 = law
        k_area, gam, act = self._k_area, self.gam, self._act
        left, right, fn = self.left, self.right, self.flux_nodes
        tol = self.tolerance * self._scale_p
        change_p = last_p = math.inf
        y = self.Y
        jac, jac_node = jac  # the conductances and their (and the flux ends') part of every node's diagonal
        sparse = None if self._tree.dense else self.op._sources
        linear = not self.deformed
        if linear:  # den = γ and dΔη/dp̄ fixed over the passes: so is the curvature bound's (s2 = 0)
            den = gam
            dde = num / den / den
            curv_max = float(_max((2.0 * k_area * dde * dde)[act])) if act.size else 0.0
        for it in range(1, self.max_iterations + 1):
            if linear:
                de = (p - c0e) / den  # f0 = 1
            else:
                den = gam - s2 * p
                de = (p * f0 - c0e) / den
                dde = num / den / den
            dq = q0 - cond * (p[right] - p[left])
            area = k_area * (two_a + de)
            # the residual: area change plus the flows out of each node's volume
            res = area * de
            res[left] += dq
            res[right] -= dq
            if y.size:
                res[fn] += y * p[fn] - b
            tmp = (k_area * de + area) * dde  # dA/dp̄ of every node
            try:
                dp = self._tree.solve(res, tmp + jac_node, jac, None if sparse is None else sparse(tmp, jac, y))
            except (RuntimeError, np.linalg.LinAlgError) as exc:
                raise SimulationError(
                    f"the free-boundary step's Newton matrix is singular at t = {self.t + self.dt:.6g} s ({exc})"
                ) from None
            p += dp
            de += dde * dp
            if it == passes:
                break
            change_p = float(_max(np.abs(dp))) if dp.size else 0.0
            if not math.isfinite(change_p):
                raise SimulationError(f"the free-boundary iteration diverged at t = {self.t + self.dt:.6g} s")
            if not linear:  # the deformed law's check (``_step``)
                self._den_min = float(_min(den[act] - s2[act] * change_p)) if act.size else float(_min(gam))
            if change_p <= tol:
                break
            if not linear:
                curv_max = float(_max((2.0 * k_area * dde * dde + tmp * (2.0 * s2) / den)[act]))
            if curv_max * change_p * change_p <= tol * float(_min(tmp[act])):
                break
            if it >= 3 and change_p <= 100 * tol and change_p >= 0.5 * last_p:
                break
            last_p = change_p
        else:
            raise SimulationError(
                f"the free-boundary iteration did not converge in {self.max_iterations} passes at "
                f"t = {self.t + self.dt:.6g} s (last relative change of the pressure {change_p / self._scale_p:.3g}); "
                "try a smaller time_step_s"
            )
        return p, de, it

    def advance(self, n_steps: int, record=None) -> None:
        """Advance by ``n_steps`` steps; ``record(k)`` at every level k reached."""
        done = 0
        while done < n_steps:
            ks = self.n + np.arange(min(4096, n_steps - done) + 1)
            ends = self.boundary(ks)
            offs = self.step_offsets(ks)
            for i in range(len(ks) - 1):
                self._next_level(ends[i], ends[i + 1], offs[i])
                if record is not None:
                    record(self.n)
            done += len(ks) - 1

    # -- the periodic start --------------------------------------------------------------------
    def start_on_expansion_orbit(self) -> None:
        """Put the state on the expansion's periodic network orbit at t = 0 (zeroth order +
        δ-correction), mapped to the moving domain as on one vessel
        (:meth:`FreeBoundary.start_on_expansion_orbit`): u(ξ) = v⁰⁰(Rξ) + η ξ ∂_r v⁰⁰(Rξ) + v⁰¹(Rξ);
        the consistent ε-correction from the expansion's (v¹⁰ at ξ = r/R, η¹⁰, its ends' states)."""
        lin = NetworkSimulation(
            self.problem,
            replace(self.numerics, start="periodic", periodic_tolerance=None),
            self.cells,
            replace(self.options, formulation="expansion", corrections=("delta",) + self.options.corrections),
        )
        lv = lin.current()
        first = lin._first_level()
        z, d = lv["zeroth"], first["delta"]
        phi, unit = lin.op.phi, self.unit
        nf = unit.n_free
        v00 = unit.full(phi @ z.w)
        dv00 = unit.gradient_nodes(v00)  # ∂_ξ at the unit radius: R ∂_r
        eta_c = 0.5 * (z.eta[self.left] + z.eta[self.right])
        assert d.g is not None
        u = v00[:nf] + self.xi[:nf, None] * (eta_c / self.R_cell)[None] * dv00[:nf] + phi @ d.w + d.g[None]
        self.n = 0
        self.set_state(z.eta + d.eta, u, z.x + d.x)
        if self.epsilon:
            e = lv["epsilon"]
            self.v10 = np.asfortranarray(phi @ e.w)
            self.state10.eta = e.eta.copy()
            self.state10.ends = np.array(e.x, dtype=float)

    def start_periodic(self) -> None:
        """Start on the periodic state to ``periodic_tolerance``, found by shooting on the
        network's one-period map from the expansion's orbit; :attr:`shooting` reports it."""
        self.start_on_expansion_orbit()
        tol = self.numerics.periodic_tolerance
        assert tol is not None
        self.shooting = shoot_periodic(self, tol)
        self.iterations.clear()
        self.corrections.clear()

    # -- observation ---------------------------------------------------------------------------
    def _node_div(self) -> sp.csr_matrix:
        if not hasattr(self, "_div"):
            nb = self.op.num
            nc = nb.n_cells
            self._div = sp.csr_matrix(
                (
                    np.concatenate([np.ones(nc), -np.ones(nc)]),
                    (np.concatenate([nb.right, nb.left]), np.concatenate([np.arange(nc)] * 2)),
                ),
                shape=(nb.n_nodes, nc),
            )
        return self._div

    def levels(self, ks: np.ndarray, eta: np.ndarray, q: np.ndarray, x: np.ndarray):
        """Pressure [Pa] and ∂η/∂t [m/s] at every node and the flows through every vessel's
        inlet and outlet sections [m³/s] at L levels ((L, N_n), (L, N_n), (L, V), (L, V)):
        at an interior node ∂η/∂t from its volume's balance, 2π(R + η)V ∂η/∂t = net inflow,
        and p from the law; at a junction or flux end the members' laws with one pressure
        and their summed balance (:func:`~pipeline.model.junction.level_relation`), so the
        end sections' flows balance at every level to round-off."""
        net = (self._node_div() @ q.T).T
        weight = 2.0 * math.pi * (self.R + eta) * self.vol  # the nodes' dA/dη V [m²]
        deta = net / weight
        p = self.level_pressure(eta, deta)
        f = 1.0 + eta / self.R if self.deformed else np.ones_like(eta)
        t_s = np.asarray(ks, dtype=float) * self.dt
        out = self._merged_nodes(t_s, weight, self.C0 / f, self.D0 / f, eta, net, x, p, deta, False)
        p[:, self.dir_nodes] = self.op.dirichlet_pressures(t_s)
        q_in, q_out = self._section_flows(q, weight * deta, out)
        return p, deta, q_in, q_out

    def correction_levels(self, ks, eta, p0, deta0, eta1, q1, x1, p1_dir):
        """The consistent ε-correction at L levels (:meth:`FreeBoundary._correction_levels` on
        the network): p¹ [Pa] and ∂η¹/∂t [m/s] at every node and its flows through every
        vessel's inlet and outlet sections [m³/s], from the zeroth order's η, p⁰, ∂η⁰/∂t
        (L, N_n), the correction's η¹ (L, N_n), cells' flows Q¹ (L, N_c), ends' states x¹
        and Dirichlet pressures p¹ (L, N_d). The linearised law p¹ f + p⁰ η¹/R = C0 η¹ +
        D0 ∂η¹/∂t (f = 1 + η⁰/R; f = 1 and no p⁰ term with the linear law), ∂η¹/∂t from the
        linearised balance of each node's volume, 2π V (a ∂η¹/∂t + η¹ ∂η⁰/∂t) = net Q¹ in, at a
        junction or flux end summed over the members with one p¹ (and the flux end's own law
        without forcing): the zeroth order's relations (:meth:`levels`) with the stiffness
        C0 − p⁰/R and the storage's extra term, so the total's end sections balance at every
        level to round-off."""
        net = (self._node_div() @ q1.T).T
        net -= (2.0 * math.pi * self.vol) * eta1 * deta0  # the storage's η¹ ∂η⁰/∂t part, moved to the inflow
        weight = 2.0 * math.pi * (self.R + eta) * self.vol
        deta1 = net / weight
        f = 1.0 + eta / self.R if self.deformed else np.ones_like(eta)
        stiff = self.C0 - p0 / self.R if self.deformed else np.broadcast_to(self.C0, eta.shape)
        p1 = (stiff * eta1 + self.D0 * deta1) / f
        t_s = np.asarray(ks, dtype=float) * self.dt
        out = self._merged_nodes(t_s, weight, stiff / f, self.D0 / f, eta1, net, x1, p1, deta1, True)
        p1[:, self.dir_nodes] = p1_dir
        q_in, q_out = self._section_flows(q1, weight * deta1 + (2.0 * math.pi * self.vol) * eta1 * deta0, out)
        return p1, deta1, q_in, q_out

    def _merged_nodes(self, t_s, weight, stiff, damp, eta, net, x, p, deta, correction: bool) -> dict:
        """p and ∂η/∂t at every junction and flux end (a pressure unknown with its member nodes)
        at the levels, written into ``p`` and ``deta`` (:func:`~pipeline.model.junction.level_relation`:
        the members' laws p = stiff η + damp ∂η/∂t with one p and their summed balance against
        the net inflow ``net`` less the flux end's outflow, of the zeroth order's end or the
        correction's, unforced). Returns every flux end node's outward flow Y p − b [m³/s] (L,)
        (the end's own law: exactly the given flow at a flow end)."""
        op, nb = self.op, self.op.num
        L = eta.shape[0]
        outflow = {}
        for g, members in zip(nb.group_pid, nb.groups, strict=True):
            y0, b0, flux_node = 0.0, np.zeros(L), None
            for i, (node, pid, bnd) in enumerate(op.bound_flux_ends(correction)):
                if pid == g:
                    y0 = bnd.end.level_admittance()
                    state = x[:, op.stateful.index(i)] if i in op.stateful else np.zeros(L)
                    b0 = bnd.end.level_offset(t_s, state)
                    flux_node = int(node)
            pg, dg = level_relation(
                weight[:, members],
                stiff[:, members],
                damp[:, members],
                eta[:, members],
                net[:, members].sum(axis=1),
                y0,
                b0,
            )
            p[:, members] = pg[:, None]
            deta[:, members] = dg
            if flux_node is not None:
                outflow[flux_node] = y0 * pg - b0
        return outflow

    def _section_flows(self, q: np.ndarray, storage: np.ndarray, outflow: dict) -> tuple[np.ndarray, np.ndarray]:
        """The flows through every vessel's inlet and outlet sections [m³/s] (L, V) from the
        cells' flows (L, N_c) and every node's storage rate (L, N_n) [m³/s]: the end cell's
        flow less its half volume's storage (at a junction); at a flux end its law's outward
        flow ``outflow`` (node → (L,), equal to the former by the balance, to round-off); at a
        Dirichlet end extrapolated from the cells."""
        nb = self.op.num
        L, V = q.shape[0], len(self.problem.segments)
        q_in, q_out = np.empty((L, V)), np.empty((L, V))
        dirs = set(self.dir_nodes.tolist())
        for v in range(V):
            first, last = int(nb.node_start[v]), int(nb.node_start[v + 1]) - 1
            c0, c1 = int(nb.cell_start[v]), int(nb.cell_start[v + 1]) - 1
            if first in outflow:
                q_in[:, v] = -outflow[first]
            elif first in dirs:
                q_in[:, v] = 1.5 * q[:, c0] - 0.5 * q[:, c0 + 1]
            else:
                q_in[:, v] = q[:, c0] + storage[:, first]
            if last in outflow:
                q_out[:, v] = outflow[last]
            elif last in dirs:
                q_out[:, v] = 1.5 * q[:, c1] - 0.5 * q[:, c1 - 1]
            else:
                q_out[:, v] = q[:, c1] - storage[:, last]
        return q_in, q_out

    def _level_pressures(self, eta: np.ndarray, vel: np.ndarray, x: np.ndarray, k: int) -> np.ndarray:
        """p at every node at L levels from η, u, x (the first level at step index k) [Pa]."""
        ks = k + np.arange(eta.shape[0])
        return self.levels(ks, eta, self.flow(eta, vel), x)[0]

    def _vr(self, a, a_left, a_right, u_left, u_right, q_left, q_right, vol, dz) -> np.ndarray:
        """v_r of (4.26) on the moving domain at nodes between two cells [m/s] (…, N_r, n)
        (:meth:`FreeBoundary._radial_velocity`): r v_r = a ∂η/∂t + a² ∫_ξ^1 s ∂_z v ds, ∂_z v
        at fixed r = ∂_z u − ξ (a_z/a) ∂_ξ u, ∂η/∂t from the node volume's balance; ``a`` the
        nodes' R + η (…, n), u_* the cells' full profiles (…, N_r, n), the rest (…, n)."""
        unit = self.unit
        xi = self.xi[:, None]
        a_z = (a_right - a_left) / dz
        u_z = (u_right - u_left) / dz
        u_xi = 0.5 * (unit.gradient_nodes(u_right) + unit.gradient_nodes(u_left))
        dvz = u_z - xi * (a_z / a)[..., None, :] * u_xi
        inner = unit.cumulative_r_integral(dvz)
        eta_t = (q_left - q_right) / (2.0 * math.pi * a * vol)
        num = (a * eta_t)[..., None, :] + (a * a)[..., None, :] * (inner[..., -1:, :] - inner)
        vr = np.zeros_like(num)
        vr[..., 1:, :] = num[..., 1:, :] / (a[..., None, :] * xi[1:])
        return vr

    def run(self, progress=None) -> NetworkResult:
        """Run the whole duration and collect every vessel's outputs (the keys of the
        expansion's network: :class:`~pipeline.model.network_simulation.VesselResult`)."""
        num_ = self.numerics
        op, nb = self.op, self.op.num
        n_steps = num_.steps(num_.duration_s, "duration_s")
        every = num_.steps(num_.output_interval_s, "output_interval_s")
        f_every = num_.steps(num_.field_interval_s, "field_interval_s")
        f_first = int(math.ceil(num_.field_start_s / self.dt - 1e-9))
        n_out = n_steps // every + 1
        V = len(self.problem.segments)
        nn, nc, nf = nb.n_nodes, nb.n_cells, self.unit.n_free
        half = nb.cell_start[:-1] + nb.cells // 2
        mid = np.column_stack([half - 1, half])  # the two cells around every vessel's midpoint
        mid_cells = mid.ravel()
        k0 = self.n
        rec = {
            "eta": np.empty((n_out, nn)),
            "q": np.empty((n_out, nc)),
            "x": np.empty((n_out, len(op.stateful))),
            "u_mid": np.empty((n_out, nf, mid_cells.size)),
        }
        eps = self.epsilon
        if eps:  # the correction's, and the Dirichlet ends' cells of the zeroth order (its dynamic pressure)
            rec |= {
                "eta1": np.empty((n_out, nn)),
                "q1": np.empty((n_out, nc)),
                "x1": np.empty((n_out, len(op.stateful))),
                "v1_mid": np.empty((n_out, nf, mid_cells.size)),
                "p1_dir": np.zeros((n_out, self.dir_nodes.size)),
            }
        total_end = eps and self.options.epsilon_boundary == "total"
        fields: dict[int, tuple] = {}
        period = self.problem.period_s
        whole = None
        if period:
            try:
                whole = num_.steps(period, "period")
            except ParameterError:
                whole = None
        bal_from = 0 if whole is None else max(0, n_steps - whole)
        first_cells, last_cells = nb.cell_start[:-1], nb.cell_start[1:] - 1
        interior = np.zeros((V, nn))
        for v in range(V):
            interior[v, nb.node_start[v] + 1 : nb.node_start[v + 1] - 1] = math.pi * self.vol[nb.node_start[v] + 1]
        moved = np.zeros(V)
        stored: dict[int, np.ndarray] = {}
        # the profiles' norms ‖a v‖ over every vessel's cells on the judged part (the correction's size)
        cell_vessel = np.repeat(np.arange(V), nb.cells)
        norms = np.zeros((2, V))
        tick = max(1, n_steps // 100)
        t0 = time.perf_counter()

        def record(k: int) -> None:
            st = self.state0
            i_step = k - k0
            if i_step % every == 0:
                i = i_step // every
                rec["eta"][i] = st.eta
                rec["q"][i] = self.flow(st.eta, st.vel)
                rec["x"][i] = st.ends
                rec["u_mid"][i] = st.vel[:, mid_cells]
                if eps:
                    rec["eta1"][i] = self.state10.eta
                    rec["q1"][i] = self.flow(st.eta, self.v10)
                    rec["x1"][i] = self.state10.ends
                    rec["v1_mid"][i] = self.v10[:, mid_cells]
                    if total_end:
                        rec["p1_dir"][i] = self._dynamic_end_pressure(st.vel)
                if not np.isfinite(rec["q"][i]).all() or (eps and not np.isfinite(rec["q1"][i]).all()):
                    raise SimulationError(f"the solution became non-finite at t = {k * self.dt:.6g} s")
            if i_step >= f_first and (i_step - f_first) % f_every == 0:
                fields[i_step] = (st.eta.copy(), np.array(st.vel), st.ends.copy()) + (
                    (self.state10.eta.copy(), np.array(self.v10), self.state10.ends.copy()) if eps else ()
                )
            if i_step > bal_from:  # the exact discrete balance: the midpoint flows of the step
                qbar = self.step_mid_flows()
                if eps:
                    qbar = qbar + self.last_step["q1_mid_m3_s"]
                moved[:] += self.dt * (qbar[first_cells] - qbar[last_cells])
            if i_step >= bal_from and i_step in (bal_from, n_steps):
                a_n = self.R + st.eta
                stored[i_step] = interior @ (a_n * a_n + (2.0 * a_n * self.state10.eta if eps else 0.0))
            if eps and i_step >= bal_from:
                a_c = self.cell_radius(st.eta)
                for row, u in enumerate((st.vel, self.v10)):
                    w = u * a_c
                    np.maximum(
                        norms[row], np.bincount(cell_vessel, np.sum(w * (self.Mh @ w), axis=0), V), out=norms[row]
                    )
            if progress is not None and i_step % tick == 0:
                progress(i_step / n_steps)

        record(k0)
        with np.errstate(over="ignore", invalid="ignore"):
            self.advance(n_steps, record)
        t_s = np.arange(n_out) * every * self.dt
        ks = k0 + np.arange(n_out) * every
        eta, q, x = rec["eta"], rec["q"], rec["x"]
        p, deta, qin, qout = self.levels(ks, eta, q, x)
        # the totals: the zeroth order and the consistent ε-correction (its η¹, p¹, Q¹, v¹)
        eta_t, p_t, qin_t, qout_t, q1 = eta, p, qin, qout, np.zeros_like(q)
        if eps:
            q1 = rec["q1"]
            p1, _, q1in, q1out = self.correction_levels(ks, eta, p, deta, rec["eta1"], q1, rec["x1"], rec["p1_dir"])
            eta_t, p_t, qin_t, qout_t = eta + rec["eta1"], p + p1, qin + q1in, qout + q1out
        f_levels = sorted(fields)
        f_t = np.array(f_levels, dtype=float) * self.dt
        if f_levels:
            f_eta = np.stack([fields[k][0] for k in f_levels])
            f_vel = np.stack([fields[k][1] for k in f_levels])
            f_x = np.stack([fields[k][2] for k in f_levels])
            f_q = self.flow(f_eta, f_vel)
            f_ks = k0 + np.array(f_levels)
            f_p, f_deta = self.levels(f_ks, f_eta, f_q, f_x)[:2]
            f_eta_t, f_vel_t = f_eta, f_vel
            if eps:
                f_eta1 = np.stack([fields[k][3] for k in f_levels])
                f_v1 = np.stack([fields[k][4] for k in f_levels])
                f_x1 = np.stack([fields[k][5] for k in f_levels])
                f_dir = np.zeros((len(f_levels), self.dir_nodes.size))
                if total_end:
                    f_dir = np.array([self._dynamic_end_pressure(u) for u in f_vel])
                f_p1 = self.correction_levels(f_ks, f_eta, f_p, f_deta, f_eta1, self.flow(f_eta, f_v1), f_x1, f_dir)[0]
                f_p, f_eta_t, f_vel_t = f_p + f_p1, f_eta + f_eta1, f_vel + f_v1
        unit = self.unit
        nr = unit.n_nodes
        vessels: dict[str, VesselResult] = {}
        warnings: list[str] = []
        changes = {}

        def full(u: np.ndarray) -> np.ndarray:
            """Free values (…, n_free, n) → all radial nodes (…, N_r, n) (0 at the wall)."""
            out = np.zeros(u.shape[:-2] + (nr, u.shape[-1]))
            out[..., :nf, :] = u
            return out

        for v, seg in enumerate(self.problem.segments):
            ns_, cs = nb.vessel_nodes(v), nb.vessel_cells(v)
            k = int(nb.cells[v])
            j = ns_.start + k // 2
            cl, cr = mid[v]
            dz = seg.vessel.length_m / k
            u2 = full(rec["u_mid"][:, :, 2 * v : 2 * v + 2])  # (L, N_r, 2)
            a_c = self.cell_radius(eta)[:, [cl, cr]]
            a_j = self.R[j] + eta[:, [j]]
            vr_mid = self._vr(
                a_j, a_c[:, :1], a_c[:, 1:], u2[:, :, :1], u2[:, :, 1:], q[:, [cl]], q[:, [cr]], self.vol[j], dz
            )[:, :, 0]
            if eps:  # v_r is the zeroth order's (as on one vessel), v_z the total
                u2 = u2 + full(rec["v1_mid"][:, :, 2 * v : 2 * v + 2])
            vz_mid = 0.5 * (u2[:, :, 0] + u2[:, :, 1])
            zero = np.zeros(n_out)
            q_mid = 0.5 * (q[:, cl] + q[:, cr])
            q1_mid = 0.5 * (q1[:, cl] + q1[:, cr])
            cols = {
                "time_s": t_s,
                "eta_mid_m": eta_t[:, j],
                "diameter_mid_m": 2.0 * (self.R[j] + eta_t[:, j]),
                "pressure_inlet_pa": p_t[:, ns_.start],
                "pressure_mid_pa": p_t[:, j],
                "pressure_outlet_pa": p_t[:, ns_.stop - 1],
                "flow_inlet_m3_s": qin_t[:, v],
                "flow_mid_m3_s": q_mid + q1_mid if eps else q_mid,
                "flow_outlet_m3_s": qout_t[:, v],
                "vz_axis_mid_m_s": vz_mid[:, 0],
                "eta00_mid_m": eta[:, j],
                "eta01_mid_m": zero,
                "flow00_mid_m3_s": q_mid,
                "flow01_mid_m3_s": zero,
                "flow10_mid_m3_s": q1_mid,
                "eta10_mid_m": rec["eta1"][:, j] if eps else zero,
                "eta_inlet_m": eta_t[:, ns_.start],
                "eta_outlet_m": eta_t[:, ns_.stop - 1],
            }
            if isinstance(seg.outlet, WindkesselEnd):
                i = next(i for i, (node, _, _) in enumerate(op.flux_ends) if node == ns_.stop - 1)
                cols[WINDKESSEL_COLUMN] = x[:, op.stateful.index(i)]
            columns = network_probe_columns(seg)
            probes = {c: np.ascontiguousarray(cols[c]) for c in columns}
            if not all(np.isfinite(a).all() for a in probes.values()):
                raise SimulationError(f"vessel {seg.name!r}: the solution became non-finite")
            if f_levels:
                vz_f = full(f_vel[:, :, cs])  # the zeroth order's (v_r), then the total's
                a_f = self.cell_radius(f_eta)[:, cs]
                inner = np.arange(ns_.start + 1, ns_.stop - 1)
                qv = f_q[:, cs]
                vr_in = self._vr(
                    self.R[inner] + f_eta[:, inner],
                    a_f[:, :-1],
                    a_f[:, 1:],
                    vz_f[:, :, :-1],
                    vz_f[:, :, 1:],
                    qv[:, :-1],
                    qv[:, 1:],
                    self.vol[inner],
                    dz,
                )
                vr_f = np.empty((len(f_levels), nr, k + 1))
                vr_f[:, :, 1:-1] = vr_in
                vr_f[:, :, 0] = 2 * vr_in[:, :, 0] - vr_in[:, :, 1] if k > 2 else vr_in[:, :, 0]
                vr_f[:, :, -1] = 2 * vr_in[:, :, -1] - vr_in[:, :, -2] if k > 2 else vr_in[:, :, -1]
                eta_f, p_f = f_eta_t[:, ns_], f_p[:, ns_]
                if eps:
                    vz_f = full(f_vel_t[:, :, cs])
            else:
                vz_f, vr_f = np.empty((0, nr, k)), np.empty((0, nr, k + 1))
                eta_f = p_f = np.empty((0, k + 1))
            z = np.linspace(0.0, seg.vessel.length_m, k + 1)
            mass = None  # the steps' midpoint flows against the interior nodes' area: exact to the Newton tolerance
            if n_steps > bal_from and bal_from in stored and n_steps in stored:
                change = float(stored[n_steps][v] - stored[bal_from][v])
                qf = q[:, int(first_cells[v])] + q1[:, int(first_cells[v])]
                scale = float(np.ptp(qf)) or float(np.abs(qf).max())
                mass = (float(moved[v]) - change) / ((n_steps - bal_from) * self.dt * (scale or 1.0))
            # the correction's size: max ‖a v¹‖ over max ‖a v⁰‖ on the vessel's cells (judged part)
            sizes = {"epsilon": math.sqrt(norms[1, v] / norms[0, v])} if eps and norms[0, v] > 0 else {}
            regime, residual = vessel_regime(
                seg, self.problem, self.options, t_s, eta_t[:, ns_], probes, mass, bal_from * self.dt, sizes
            )
            warnings.extend(f"vessel {seg.name!r}: {w}" for w in regime["outside"])
            vessels[seg.name] = VesselResult(
                segment=seg,
                time_s=t_s,
                probes=probes,
                r_m=self.R[j] * self.xi,
                z_m=z,
                zc_m=0.5 * (z[:-1] + z[1:]),
                vz_mid_m_s=vz_mid,
                vr_mid_m_s=vr_mid,
                eta_zt_m=eta_t[:, ns_].copy(),
                field_time_s=f_t,
                eta_field_m=eta_f,
                pressure_field_pa=p_f,
                vz_field_m_s=vz_f,
                vr_field_m_s=vr_f,
                cells=k,
                regime=regime,
                r_mid_m=self.xi[None, :] * (self.R[j] + eta_t[:, j])[:, None],
                verification={"mass_balance": mass, "flow_end_residual": residual},
            )
            if period:
                ch = cycle_change(t_s, {c: probes[c] for c in PERIODICITY_COLUMNS}, period)
                if ch is not None:
                    changes[seg.name] = ch["max"]
        return self._result(t_s, n_steps, vessels, warnings, changes, qin_t, qout_t, bal_from, t0)

    def _result(self, t_s, n_steps, vessels, warnings, changes, qin, qout, bal_from, t0) -> NetworkResult:
        """The :class:`NetworkResult` of a run: periodicity (with the shooting's report),
        the mass balance at every junction and the worst of the vessels' verification."""
        period = self.problem.period_s
        tol = self.numerics.periodic_tolerance
        change = worst_change(changes)
        cycles = n_steps * self.dt / period if period else None
        periodicity = {
            "period_s": period,
            "cycles": None if cycles is None else round(cycles, 9),
            "change": change,
            "tolerance": tol,
            "met": None if tol is None or change is None else bool(change["max"] <= tol),
        }
        if self.shooting is not None and tol is not None:
            periodicity["shooting"] = self.shooting.summary(tol)
            if not self.shooting.converged:
                warnings.append(
                    f"the periodic start's shooting did not reach {tol:g} in {self.shooting.periods} periods "
                    f"(residual {self.shooting.residual:.3g}): the run stepped on from its best state"
                )
        verification = network_verification(self.problem, vessels, qin, qout, [bal_from * self.dt, n_steps * self.dt])
        return NetworkResult(
            problem=self.problem,
            numerics=self.numerics,
            options=self.options,
            time_s=t_s,
            vessels=vessels,
            wall_time_s=time.perf_counter() - t0,
            steps=n_steps,
            periodicity=periodicity,
            warnings=warnings,
            cells=dict(self.cells),
            verification=verification,
        )


def free_boundary_network(
    problem: NetworkProblem,
    numerics: Numerics,
    cells: dict[str, int],
    options: ModelOptions,
    periodic_solution: str = "stepped",
    radial_nodes: dict[str, int] | None = None,
) -> NetworkFreeBoundary:
    """The free-boundary problem on a network from a configuration's arguments
    (:func:`~pipeline.model.network_formulation.make_network_simulation` chooses the formulation):
    it steps (no semi-discrete periodic solution), and its vessels share one radial basis, so
    one count of ``radial_nodes`` for all."""
    if periodic_solution != "stepped":
        raise ParameterError(
            "numerics.periodic_solution", periodic_solution, '"stepped" with formulation = "free-boundary"'
        )
    if radial_nodes is not None:
        counts = set(radial_nodes.values())
        if len(counts) > 1:
            raise ParameterError(
                "radial_nodes", radial_nodes, 'one count for every vessel with formulation = "free-boundary"'
            )
        numerics = replace(numerics, radial_nodes=int(counts.pop()))
    return NetworkFreeBoundary(problem, numerics, cells, options)
