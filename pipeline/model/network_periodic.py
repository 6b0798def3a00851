"""The discrete periodic state of a network: the fixed point of one period of the coupled
Crank–Nicolson step (:meth:`~pipeline.model.network_operator.NetworkOperator.step`), one
sparse complex solve per harmonic over all vessels.

As for one vessel (:mod:`pipeline.model.periodic`), the step is a linear map with periodic
data, so each harmonic z = e^{2πik/N} of the data gives one harmonic of the orbit from the
step's own equations with x^{n+1} → z x̂:

    modes       z ŵ = a ŵ − b Ĝ                  → ŵ = −b Ĝ/(z − a),  Q̂^{n+1/2} = −σ_c(z) Ĝ
    wall        z η̂ = η̂ + (P̂ − C η̂)/γ            → η̂ = P̂/a_z,  a_z = C + γ(z − 1)
    end states  z x̂ = A x̂ + B P̂ + ê             → x̂ = (B P̂ + ê)/(z − A)
    mass        Σ_k W_k (z − 1) η̂_k/Δt = div Q̂ − (Y P̂ − ĉx̂ − d̂)

which leaves one sparse system in P̂ over the whole tree per harmonic
(:meth:`~pipeline.model.network_operator.NetworkOperator.harmonic_systems`). Its graph is the
tree of the pressure unknowns, so it is eliminated from the leaves to the root without fill,
for all harmonics at once (:class:`~pipeline.model.linalg.TreeSolver`): the cost is linear in
the cells and the harmonics.

The Nyquist harmonic (z = −1, N even) is zero: every datum of a Crank–Nicolson step is the
mean of two consecutive levels (the mid-step Dirichlet pressure, the θ-point flow of a flow
end) or a constant (the resistances' and Windkessels' offsets), and (1 + z) = 0 there. The
homogeneous system's zero is its orbit (the only one with a viscoelastic wall; with an
elastic wall the undamped ±1 mode of the algebraic wall law makes it the one without that
mode), which is also where the elastic wall's a_z vanishes.

The corrections (:class:`PeriodData`) are the same step with sources (the single vessel's
(5.3) data, :meth:`~pipeline.model.network_operator.NetworkOperator.step`): with q̂, ŝ, ê,
the lifted flow f̂ and the modal load l̂ of one period,

    modes       ŵ = (−b (Ĝ + ê) + l̂)/(z − a),  Q̂^{n+1/2} = −σ_c(z)(Ĝ + ê) + λ̂ + f̂,
                λ̂ = Σ_i (q_row_i/2) l̂_i (1 + z)/(z − a_i)
    wall        η̂ = (P̂ − q̂)/a_z
    mass        Σ_k W_k (z − 1)(P̂ − q̂_k)/(a_k Δt) = div Q̂ + Σ_k W_k ŝ_k − (Y P̂ − ĉx̂ − d̂)

so the same tree system with a right-hand side of sources. The load's part is not taken from
its transform, which is n_free times the size of the others: λ̂ is the transform of the
flow Σ_i (q_row_i/2)(u_i^n + u_i^{n+1}) of the load's own modal response u^{n+1} = a u^n + l^n,
and its level-0 value, the load's part of ŵ, is that response's periodic value
u^0 = v^N/(1 − a^N) (v the response from rest). Writing u^n = a^n u^0 + v^n,

    λ̂ = F̂_v + Σ_i (q_row_i/2)(1 + a_i) z v_i^N / (N (z − a_i))

(F_v the flow of v), so one sweep of the period in chunks of steps (:class:`PeriodSweep`)
holds the per-node and per-cell series and O(n_free × cells) for the load, never one
period of loads. The sources' differences over a step
(the δ-correction's ŝ and ê) have a Nyquist part, which is solved when every wall is
viscoelastic; with an elastic wall a_z vanishes there and the ±1 mode of the junction's
elastic members is not determined by the step, so it is left out (its data are the aliasing
of the zeroth order's harmonics: ``tests/test_network_corrections.py`` measures the return
of one stepped period); the load's response then leaves out its own Nyquist part,
l̂_{N/2}/(−1 − a), accumulated in the sweep as (1/N) Σ_n (−1)^n l^n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network_operator import NetworkOperator

__all__ = ["periodic_network_state", "PeriodData", "PeriodSweep"]


@dataclass
class PeriodData:
    """The data of the N steps of one period of a correction (first axis = step, at
    t^{n+1/2}; :meth:`~pipeline.model.network_operator.NetworkOperator.step`'s ``src``),
    the momentum load as its response's flow and end value (module docstring).

    Attributes
    ----------
    p_mid : ndarray (N, N_d)
        Dirichlet pressures [Pa].
    p_level0 : ndarray (N_d,)
        Dirichlet pressures at level 0 [Pa] (an elastic Dirichlet end's η).
    d : ndarray (N, N_f)
        Data part of the flux ends' outflow offsets [m³/s] (zero for the laws without forcing).
    q, s : ndarray (N, N_n) or None
        Pressure-law offset [Pa] and mass source [m/s] at the nodes; ``q0`` (N_n,) q at level 0.
    e, flux : ndarray (N, N_c) or None
        Uniform cell forcing [Pa/m] and lifted wall flow [m³/s].
    load_flow : ndarray (N, N_c) or None
        Σ_i (q_row_i/2)(v_i^n + v_i^{n+1}) [m³/s] of the response from rest
        v^{n+1} = a v^n + l^n to the modal increments l of a momentum source.
    load_end : ndarray (n_free, N_c) or None
        v^N [m/s].
    load_nyquist : ndarray (n_free, N_c) or None
        l̂ at z = −1, (1/N) Σ_n (−1)^n l^n [m/s] (N even).
    """

    p_mid: np.ndarray
    p_level0: np.ndarray
    d: np.ndarray
    q: np.ndarray | None = None
    q0: np.ndarray | None = None
    s: np.ndarray | None = None
    e: np.ndarray | None = None
    flux: np.ndarray | None = None
    load_flow: np.ndarray | None = None
    load_end: np.ndarray | None = None
    load_nyquist: np.ndarray | None = None


class PeriodSweep:
    """One correction's :class:`PeriodData`, gathered chunk by chunk of consecutive steps
    as the zeroth order sweeps one period: the per-node and per-cell series are stored, a
    momentum load is folded into its response as it comes (module docstring), so a chunk's
    loads can be dropped once added.

    Parameters
    ----------
    op : NetworkOperator
    n_period : int
        Steps N of the period.
    """

    #: the series a chunk may carry, besides the load (:class:`PeriodData`'s names)
    SERIES = ("p_mid", "d", "q", "s", "e", "flux")

    def __init__(self, op: NetworkOperator, n_period: int) -> None:
        self.op, self.N = op, int(n_period)
        self.n = 0
        self.series: dict[str, np.ndarray] = {}
        self.p_level0: np.ndarray | None = None
        self.q0: np.ndarray | None = None
        self.v: np.ndarray | None = None
        self.nyquist: np.ndarray | None = None

    @classmethod
    def bytes_needed(cls, op: NetworkOperator, n_period: int, steps: dict) -> float:
        """The memory [bytes] the period's data of a correction whose chunks look like
        ``steps`` take in :func:`periodic_network_state`: the series and their transforms
        (N real and N/2 + 1 complex values per column; about three series' worth)."""
        width = sum(a[0].size for k, a in steps.items() if k in cls.SERIES and a is not None)
        if steps.get("load") is not None:
            width += op.num.n_cells
        return 3.0 * 8.0 * int(n_period) * width

    def add(self, steps: dict, p_level0: np.ndarray | None = None, q0: np.ndarray | None = None) -> None:
        """Add the next m steps: ``steps`` maps ``p_mid`` (m, N_d), ``d`` (m, N_f) and any of
        ``q``, ``s``, ``e``, ``flux`` and ``load`` (m, n_free, N_c) to their values (None =
        absent); ``p_level0`` and ``q0`` with the first chunk."""
        m = int(steps["p_mid"].shape[0])
        n0 = self.n
        if n0 + m > self.N:
            raise ValueError(f"{n0 + m} steps added to a period of {self.N}")
        if n0 == 0:
            self.p_level0, self.q0 = p_level0, q0
        for key in self.SERIES:
            a = steps.get(key)
            if a is None:
                continue
            if key not in self.series:
                self.series[key] = np.empty((self.N,) + a.shape[1:])
            self.series[key][n0 : n0 + m] = a
        load = steps.get("load")
        if load is not None:
            op = self.op
            if self.v is None:
                self.v = np.zeros_like(op.a)
                self.series["load_flow"] = np.empty((self.N, op.a.shape[1]))
            v = np.empty((m + 1,) + op.a.shape)
            v[0] = self.v
            for j in range(m):
                np.multiply(op.a, v[j], out=v[j + 1])
                v[j + 1] += load[j]
            self.series["load_flow"][n0 : n0 + m] = np.einsum("ic,kic->kc", 0.5 * op.q_row, v[:-1] + v[1:])
            self.v = v[-1]
            if self.N % 2 == 0:
                sign = 1.0 - 2.0 * (np.arange(n0, n0 + m) % 2)
                part = np.einsum("k,kic->ic", sign, load) / self.N
                self.nyquist = part if self.nyquist is None else self.nyquist + part
        self.n += m

    def data(self) -> PeriodData:
        """The period's data, once all N steps are added."""
        if self.n != self.N:
            raise ValueError(f"{self.n} of the period's {self.N} steps added")
        assert self.p_level0 is not None
        get = self.series.get
        return PeriodData(
            self.series["p_mid"],
            self.p_level0,
            self.series["d"],
            q=get("q"),
            q0=self.q0,
            s=get("s"),
            e=get("e"),
            flux=get("flux"),
            load_flow=get("load_flow"),
            load_end=self.v,
            load_nyquist=self.nyquist,
        )


#: harmonics × pressure unknowns one tree elimination takes at most (three complex arrays of
#: this many values: a few tens of MB)
TREE_VALUES = 2**20

#: a harmonic whose data are below this fraction of the data's largest harmonic is round-off
#: of the DFT (a Fourier forcing's absent harmonics): its share of the orbit is not computed
ROUND_OFF = 1e-15


def _forced(ks: np.ndarray, hats: list) -> np.ndarray:
    """Which of the harmonics ``ks`` the data ``hats`` force above round-off (the mean always:
    it carries the end states' constant parts). Each datum is judged against its own largest
    harmonic, so a small datum beside a large one is kept."""
    keep = ks == 0
    for h in hats:
        if h[0].size == 0:
            continue
        amp = np.abs(h.reshape(h.shape[0], -1)).max(axis=1)
        top = amp.max(initial=0.0)
        if top > 0:
            keep |= amp[ks] > ROUND_OFF * top
    return keep


def periodic_network_state(
    op: NetworkOperator, n_period: int, data: PeriodData | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """η (N_n,) [m], the modal velocities (n_free, N_c) [m/s] and the end states (N_s,) [Pa]
    at level 0 of the periodic orbit of N = ``n_period`` steps: of the zeroth order, or of a
    correction driven by ``data`` (its flux ends' laws without forcing)."""
    N = int(n_period)
    correction = data is not None
    if data is None:
        t = np.arange(N + 1) * op.dt
        p_dir = op.dirichlet_pressures(t)
        p_mid, p0, d = 0.5 * (p_dir[:-1] + p_dir[1:]), p_dir[0], op.flux_offsets(t)
    else:
        p_mid, p0, d = data.p_mid, data.p_level0, data.d
    n_k = N // 2 + 1

    def dft(a):
        return None if a is None else np.fft.rfft(a, axis=0)[:n_k] / N

    p_hat, d_hat = dft(p_mid), dft(d)
    q_hat, s_hat, e_hat_c, f_hat, y_hat = (
        (None,) * 5 if data is None else (dft(data.q), dft(data.s), dft(data.e), dft(data.flux), dft(data.load_flow))
    )
    v_end = None if data is None else data.load_end
    load_coef = None if v_end is None else 0.5 * op.q_row * (1.0 + op.a) * v_end / N
    A, B, e, c = op.state_coefficients(correction)
    num = op.num
    na = num.n_active
    eta = np.zeros(num.n_nodes)
    w = np.zeros_like(op.a)
    x = np.zeros(len(op.stateful))
    st_nodes = op.flux_nodes[op.stateful] if op.stateful else np.zeros(0, dtype=int)
    st_rows = op.flux_rows[op.stateful] if op.stateful else np.zeros(0, dtype=int)
    ks = np.arange(n_k)
    # the Nyquist harmonic: zero for the zeroth order; a correction's where every wall is
    # viscoelastic (module docstring)
    skip_nyquist = N % 2 == 0 and (data is None or bool(np.any(op.D == 0.0)))
    if skip_nyquist:
        ks = ks[ks != N // 2]
    if data is None:  # the zeroth order: only the harmonics its data force (a correction's load forces all)
        ks = ks[_forced(ks, [p_hat, d_hat])]
    chunks = [ch for ch in np.array_split(ks, max(1, int(np.ceil(ks.size * op.a.size / 2**21)))) if ch.size]
    # one tree elimination serves many chunks (its cost is a Python loop over the tree's depth,
    # whatever the number of harmonics it carries): up to TREE_VALUES harmonics × unknowns
    groups: list[list[np.ndarray]] = []
    for ch in chunks:
        if not groups or sum(g.size for g in groups[-1]) + ch.size > max(1, TREE_VALUES // max(1, na)):
            groups.append([])
        groups[-1].append(ch)
    for group in groups:
        systems = []
        for chunk in group:
            z = np.exp(2j * np.pi * chunk / N)
            diag, off, vals, a_z, sigma = op.harmonic_systems(z)
            rhs = np.zeros((chunk.size, na), dtype=complex)
            rhs[:, op.flux_rows] += d_hat[chunk]
            e_hat = np.where((chunk == 0)[:, None], e[None, :], 0.0)
            if op.stateful:
                rhs[:, st_rows] += c * e_hat / (z[:, None] - A)
            rhs -= op.coupling_rhs(vals, p_hat[chunk])
            # the sources' flows and storage (module docstring)
            extra = None
            if e_hat_c is not None:
                extra = -sigma * e_hat_c[chunk]
            if f_hat is not None:
                extra = f_hat[chunk] if extra is None else extra + f_hat[chunk]
            if y_hat is not None and load_coef is not None:
                # λ̂ = F̂_v + Σ_i (q_row_i/2)(1 + a_i) z v_i^N / (N (z − a_i)) (module docstring)
                part = y_hat[chunk] + op.modal_sum(load_coef, z, z)
                extra = part if extra is None else extra + part
            if extra is not None:
                rhs += (op.divergence @ extra.T).T
            node = None
            if q_hat is not None:
                node = op.W[None] * (z[:, None] - 1.0) * q_hat[chunk] / (a_z * op.dt)
            if s_hat is not None:
                node = op.W[None] * s_hat[chunk] if node is None else node + op.W[None] * s_hat[chunk]
            if node is not None:
                rhs += (op.gather @ node.T).T
            systems.append((diag, off, rhs))
        rhs_all = np.concatenate([sy[2] for sy in systems])
        if op.tree is not None:
            solved = op.tree.solve(
                np.concatenate([sy[0] for sy in systems]), np.concatenate([sy[1] for sy in systems]), rhs_all
            )
        else:
            solved = rhs_all
        first = 0
        for chunk in group:
            weight = np.where((chunk == 0) | (2 * chunk == N), 1.0, 2.0)
            z = np.exp(2j * np.pi * chunk / N)
            a_z = op.C[None] + op.gamma[None] * (z[:, None] - 1.0)  # as harmonic_systems
            e_hat = np.where((chunk == 0)[:, None], e[None, :], 0.0)
            p = np.empty((chunk.size, na + num.n_dirichlet), dtype=complex)
            p[:, :na] = solved[first : first + chunk.size]
            first += chunk.size
            p[:, na:] = p_hat[chunk]
            pn = p[:, num.pid]
            grad = (pn[:, num.right] - pn[:, num.left]) / op.dz
            if e_hat_c is not None:
                grad = grad + e_hat_c[chunk]
            eta += np.einsum("k,kn->n", weight, (pn if q_hat is None else pn - q_hat[chunk]) / a_z).real
            for grp in op.groups:  # every cell's own modes only (a cell's others stay zero)
                nf, gc = grp.n_free, grp.cells
                w_hat = -op.b[None, :nf, gc] * grad[:, None, gc] / (z[:, None, None] - op.a[None, :nf, gc])
                w[:nf, gc] += np.einsum("k,kic->ic", weight, w_hat).real
            if op.stateful:
                x += np.einsum("k,ks->s", weight, (B * pn[:, st_nodes] + e_hat) / (z[:, None] - A)).real
    if v_end is not None:
        # the load's part of ŵ at level 0: its response's periodic value u⁰, less the Nyquist
        # harmonic where that is left out
        w += v_end / (1.0 - op.a**N)
        if skip_nyquist and data is not None and data.load_nyquist is not None:
            w -= data.load_nyquist / (-1.0 - op.a)
    # an elastic Dirichlet end holds η = (P − q)/C at every level
    for i, (node, _, _) in enumerate(op.dir_ends):
        if op.D[node] == 0.0:
            q0 = 0.0 if data is None or data.q0 is None else data.q0[node]
            eta[node] = (float(p0[i]) - q0) / op.C[node]
    return eta, w, x
