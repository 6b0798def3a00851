"""The periodic state of the free-boundary problem (4.17) by shooting: Newton's method on the
one-period map with a linearised Jacobian, accelerated by Anderson mixing.

For periodic forcing of period T = N Δt the periodic state is the fixed point of the map
Φ: x(0) ↦ x(T) of N steps of the scheme (:class:`~pipeline.model.free_boundary.FreeBoundary`),
x = (η at the nodes, v_z at the free radial nodes of every cell, the states of stateful ends,
v_z¹ of the ε-correction). Stepping, x_{k+1} = Φ(x_k), converges only as fast as Φ's slowest
modes decay: on the latex tube the mean flow's viscous mode (0.85 a period; R²/(ν j₀₁²) = 6 s),
the ε-correction's heat modes in every cell (0.85 too) and a dozen lightly damped waves of the
elastic tube (0.56–0.75 a period). Plain Anderson acceleration needs about one evaluation per
such eigenvalue (22 periods for 1e-8, against 93 stepped).

Newton's step on g(x) = Φ(x) − x is δx = (I − J)⁻¹ g with J = ∂Φ/∂x. Here J is replaced by a
linearisation that costs about one period to build and nothing to apply:

* **the zeroth order** (η, v_z, end states): J₀₀ ≈ A₃^{N₃} A₂^{N₂} A₁^{N₁}, the period cut
  into ``segments`` segments of N_k steps and A_k the Jacobian of one step at the segment's
  mean state of the orbit with the segment's mean end data (a steady linearisation
  per segment: its waves have that part of the orbit's stiffness and radius), by forward
  differences of :meth:`FreeBoundary.step` (one step per unknown and segment:
  ``jacobian_steps``), the powers by repeated squaring. One segment (the period-mean state)
  costs a third of the steps but converges more slowly: on the latex tube without the
  ε-correction 8 periods + 194 steps = 8.49 periods' cost, against 6 + 582 = 7.46 with three
  (two: 8.97; four: 7.94; six: 7.91), so a single vessel uses :data:`SEGMENTS` = 3; where one
  segment converges quickly the extra steps are a loss (the carotid: 3.34 against 4.03; the
  network free boundary's test bifurcation: 5.98 against 9.94), so the default is 1;
* **the consistent ε-correction** (η¹, v¹ and its ends' states; its pressure couples the
  cells, so the elimination below does not apply) is linearised with the zeroth order in the
  same A_k at no extra step: its response to the zeroth order's unknowns (the convective source,
  the cells' geometry) is read from the same forward-difference steps, and its own one-step map
  is taken to be the zeroth order's block A₀₀ in its coordinates (the correction's step is the
  zeroth order's linearised, up to the O(εδ) terms it leaves out). Forward differences of its
  own columns too cost twice the steps for the same periods (latex tube: 8 + 1161 steps =
  10.90 periods' cost, against 8 + 582 = 9.46);
* **the ε-correction** v_z¹ of (4.26) ("epsilon-paper") is affine in itself given the zeroth order's orbit (its
  source is the zeroth order's convection, its cells the zeroth order's geometry; it does not
  act back), cell by cell: v_z¹(T) = T_e v_z¹(0) + f_e. T_e, the product of the steps'
  matrices (:meth:`FreeBoundary.heat_step_matrix`), is formed while the period is stepped, at
  no extra step; so each period sets v_z¹ to the exact periodic state of the orbit just
  stepped, v_z¹* = (I − T_e)⁻¹ f_e, and the ε-correction converges with the zeroth order.
  (The coupling ∂v_z¹/∂(zeroth order) is left out of the preconditioner: its effect is the lag
  of v_z¹* behind the zeroth-order iterate, which the elimination removes at the end.)

With P = (I − J₀)⁻¹ the iteration is Anderson acceleration (Walker & Ni, SIAM J. Numer. Anal.
49(4), 2011, "Anderson acceleration for fixed-point iterations", with mixing 1) of the
preconditioned map x ↦ x + P g(x), depth 5: the linearisation's error leaves a few modes that
the mixing removes. One stepped period per iteration; the cost reported is the periods
stepped plus the linearisation's steps as a fraction of a period.

*Large networks.* The dense linearisation costs one step per unknown and segment, the
matrix power n³ log N and n² memory: on the aortic bifurcation's 821 unknowns 822 steps and
3.0 s of processor time to 1e-8 in 4 periods, with its consistent ε-correction's 1642 11.4 s in
7 periods; ADAN56's 64,908 (n_free = 29) would need 65,000 steps and 34 GB a matrix. Beyond
:data:`DENSE_UNKNOWNS` (``method = "auto"``) the iteration is matrix-free: Anderson
acceleration of Φ itself (P = I), one period an iteration and DEPTH state vectors of memory.
On the linearised map it is GMRES on (I − J) x = g with one Jacobian–vector product per period
(Walker & Ni, above: Anderson(m) and GMRES(m) have the same iterates for linear maps), i.e. a
Jacobian-free Newton–Krylov method without the outer iteration's extra periods; it needs about
one period per eigenvalue of J above the tolerance's reach. Measured on the bifurcation to
1e-8 (``benchmarks/bench_network_free_boundary.py --periodic``, one BLAS thread, load 3.7):
10 periods, 3.6 s against the dense 3.0 s; with ε 14 periods, 7.4 s against 11.4 s; plain
stepping from the same start 20 periods (6.3 s), the spectrum of J being 0.64, 0.41, 0.34, …
(11 eigenvalues above 0.3, 39 above 0.1). The dense path stays where its fewer periods are
cheap, the single vessel's (a few hundred unknowns) and networks up to :data:`DENSE_UNKNOWNS`.

*The run's first period* is the period stepped last from the returned state: its levels are
kept as the simulation's snapshots (``sim.snapshot()``, within :data:`REPLAY_BYTES`) and the
run replays them (``sim.replay``) instead of stepping them again, with the same outputs.

The residual of a state is the largest change over one period of each block (η, v_z, end
states, v_z¹) relative to that block's largest magnitude over the first period stepped (the
orbit's scale, like the run's ``periodic_tolerance`` relative to each probe's range); for the
returned state with the ε-correction, its v_z¹ block is the exact periodic state of its orbit
(residual T v_z¹* + f − v_z¹* at round-off, computed, not assumed), and a period stepped from
it confirms it (``tests/test_shooting.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError, SimulationError

__all__ = ["ShootingReport", "shoot_periodic", "step_periods"]

#: forward-difference step of the linearisation, relative to each block's scale [-]
JACOBIAN_STEP = 1e-7
#: depth of the Anderson mixing (past iterates kept)
DEPTH = 5
#: the period's segments a single vessel's free boundary linearises, each at its own mean
#: state (:class:`~pipeline.model.free_boundary.FreeBoundary`; ``shoot_periodic``'s default is 1)
SEGMENTS = 3
#: the linearised unknowns up to which ``method = "auto"`` builds the dense linearisation;
#: beyond, the iteration is matrix-free (module docstring, *Large networks*)
DENSE_UNKNOWNS = 1000
#: the methods of :func:`shoot_periodic`
METHODS = ("auto", "newton-anderson", "anderson")
#: the memory a period's levels may take for the run to replay them [bytes]
#: (:func:`shoot_periodic` keeps the best period's and the current one's)
REPLAY_BYTES = 128 * 2**20


@dataclass
class ShootingReport:
    """What a periodic solve cost and reached.

    Attributes
    ----------
    periods : int
        Periods stepped (evaluations of the one-period map).
    residual : float
        The returned state's change over one period, per block relative to its scale [-].
    converged : bool
        Whether ``residual`` is below the tolerance.
    history : list of float
        The residual after every period.
    jacobian_steps : int
        Single steps taken to build the linearisation (0 for plain stepping).
    steps_per_period : int
        N, the steps of one period.
    method : str
        "newton-anderson" (the dense linearisation as preconditioner), "anderson"
        (matrix-free) or "stepping".
    """

    periods: int
    residual: float
    converged: bool
    history: list[float] = field(default_factory=list)
    jacobian_steps: int = 0
    steps_per_period: int = 1
    method: str = "newton-anderson"

    @property
    def cost_periods(self) -> float:
        """Everything stepped, in periods: ``periods`` + ``jacobian_steps`` / N."""
        return self.periods + self.jacobian_steps / self.steps_per_period

    def summary(self, tolerance: float) -> dict:
        """The report as ``summary.json`` records it (``periodicity.shooting``)."""
        return {
            "method": self.method,
            "tolerance": tolerance,
            "residual": self.residual,
            "converged": self.converged,
            "periods": self.periods,
            "jacobian_steps": self.jacobian_steps,
            "steps_per_period": self.steps_per_period,
            "cost_periods": round(self.cost_periods, 6),
            "history": list(self.history),
        }


class _State:
    """The state of a free-boundary simulation at the start of a period as one scaled vector:
    blocks η, v_z (free radial nodes × cells), the stateful ends' states, v_z¹."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.shape = sim.state0.vel.shape
        self.eps = bool(getattr(sim, "epsilon", False))
        #: the consistent ε-correction (η¹, v¹, its ends' states: coupled across the cells, so
        #: linearised with the zeroth order) rather than (4.26)'s v_z¹ (eliminated per cell)
        self.consistent = bool(getattr(sim, "consistent", False))
        self.stateful = [side for side, coef in enumerate(sim.system.state_coef) if coef is not None]
        self.sizes = [p.size for p in self._parts()]
        self.offsets = np.cumsum([0, *self.sizes])
        self.scales = np.ones(len(self.sizes))

    def _parts(self) -> list[np.ndarray]:
        s = self.sim
        return [
            np.asarray(s.state0.eta, float).ravel(),
            np.asarray(s.state0.vel, float).ravel(),
            np.asarray(s.state0.ends, float)[self.stateful],
            np.asarray(s.v10, float).ravel() if self.eps else np.zeros(0),
            np.asarray(s.state10.eta, float).ravel() if self.consistent else np.zeros(0),
            np.asarray(s.state10.ends, float)[self.stateful] if self.consistent else np.zeros(0),
        ]

    @property
    def linearised(self) -> np.ndarray:
        """The indices the linearised Jacobian covers: the zeroth order's blocks, and the
        consistent ε-correction's with them."""
        return np.arange(self.offsets[0], self.offsets[-1] if self.consistent else self.offsets[3])

    def mirror(self) -> tuple[np.ndarray, np.ndarray]:
        """The consistent ε-correction's unknowns in the zeroth order's layout (η¹, v¹, its ends'
        states, as η, v_z, the ends') and the factor from the zeroth order's scaled coordinates
        to the correction's: its one-step map is the zeroth order's step linearised, so in its
        own coordinates it is diag(f)⁻¹ A₀₀ diag(f), f = (correction's scale)/(zeroth's)."""
        pairs = ((4, 0), (3, 1), (5, 2))
        at = np.concatenate([np.arange(self.offsets[c], self.offsets[c + 1]) for c, _ in pairs])
        f = np.concatenate([np.full(self.sizes[c], self.scales[c] / self.scales[z]) for c, z in pairs])
        return at, f

    def block(self, x: np.ndarray, i: int) -> np.ndarray:
        return x[self.offsets[i] : self.offsets[i + 1]]

    def rescale(self, magnitude: np.ndarray) -> np.ndarray:
        """Take each block's scale from ``magnitude`` (a scaled vector of |x| maxima): the
        factor by which scaled vectors of the old scales are divided."""
        new = np.array(
            [float(np.max(self.block(magnitude, i))) if n else 0.0 for i, n in enumerate(self.sizes)], dtype=float
        )
        new[~(new > 0)] = 1.0
        self.scales = self.scales * new
        return np.concatenate([np.full(n, f) for n, f in zip(self.sizes, new, strict=True)])

    def get(self) -> np.ndarray:
        """The current state, scaled."""
        return np.concatenate([p / sc for p, sc in zip(self._parts(), self.scales, strict=True)])

    def set(self, x: np.ndarray, memory=None) -> None:
        """Put the simulation at step 0 in the (scaled) state ``x``, with the ``memory`` of
        the steps before (:meth:`FreeBoundary.memory`, of the end of the last period stepped)."""
        eta, vel, ends, v10, eta10, ends10 = (self.block(x, i) * sc for i, sc in enumerate(self.scales))
        s = self.sim
        s.n = 0
        all_ends = np.array(s.state0.ends, dtype=float)
        all_ends[self.stateful] = ends
        s.set_state(eta, vel.reshape(self.shape), all_ends, memory)
        if self.eps:
            s.v10 = np.asfortranarray(v10.reshape(self.shape))
        if self.consistent:
            s.state10.eta = eta10.copy()
            s.state10.ends[self.stateful] = ends10

    def start_memories(self, xs: np.ndarray) -> list[tuple]:
        """The memory (:meth:`set`) of L scaled states ``xs`` (L, n) at step 0 with no step
        before: the first iterate of p̄ only, every state's pressure (what the simulation's
        ``set_state`` computes without memory), for all of them at once."""
        s = self.sim
        o, sc, n = self.offsets, self.scales, xs.shape[0]
        ends = np.tile(np.asarray(s.state0.ends, float), (n, 1))
        ends[:, self.stateful] = xs[:, o[2] : o[3]] * sc[2]
        vel = (xs[:, o[1] : o[2]] * sc[1]).reshape(n, *self.shape)
        p = s.level_pressures(xs[:, o[0] : o[1]] * sc[0], vel, ends, 0)
        return [([row], None, None, None) for row in p]

    def residual(self, g: np.ndarray) -> float:
        """The largest change of any block relative to its scale (g is scaled already)."""
        return max((float(np.max(np.abs(self.block(g, i)))) for i, n in enumerate(self.sizes) if n), default=0.0)


def _nbytes(obj) -> int:
    """The bytes of the arrays a snapshot holds (shared ones counted each time)."""
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, dict):
        obj = list(obj.values())
    if isinstance(obj, (tuple, list)):
        return sum(_nbytes(o) for o in obj)
    return 0


class _Period:
    """One period stepped from a scaled state: the end state, the segments' mean states and the largest
    magnitude of the state over the period, and (with the ε-correction) T_e of every cell; with
    ``keep``, every level's snapshot (``levels``; None when they would take more than
    :data:`REPLAY_BYTES`), for the run to replay."""

    def __init__(
        self, st: _State, x: np.ndarray, n: int, record: bool, memory=None, segments: int = 1, keep: bool = False
    ) -> None:
        sim = st.sim
        st.set(x, memory)
        self.memory_in = sim.memory()
        ks = np.arange(n + 1)
        ends = sim.boundary(ks)
        offs = sim.step_offsets(ks, False)
        self.magnitude = np.abs(x)
        #: the segments' bounds (steps) and their mean states (the linearisation's points)
        self.bounds = np.linspace(0, n, segments + 1).round().astype(int)
        self.segment_means = [np.zeros_like(x) for _ in range(segments)]
        heat = None
        if st.eps and not st.consistent:
            nf, nc = st.shape
            heat = np.broadcast_to(np.eye(nf), (nc, nf, nf)).copy()
        self.levels: list | None = [] if keep else None
        for i in range(n):
            sim.step(ends[i], ends[i + 1], offs[i])
            if self.levels is not None:
                self.levels.append(sim.snapshot())
                if i == 0 and _nbytes(self.levels[0]) * n > REPLAY_BYTES:
                    self.levels = None
            if record:
                now = st.get()
                self.segment_means[int(np.searchsorted(self.bounds, i, side="right")) - 1] += now
                np.maximum(self.magnitude, np.abs(now), out=self.magnitude)
            if heat is not None:
                heat = sim.heat_step_matrix() @ heat
        self.end = st.get()
        self.memory = sim.memory()
        for k in range(segments):
            self.segment_means[k] /= max(self.bounds[k + 1] - self.bounds[k], 1)
        #: per segment: the mean end data, Dirichlet pressures [Pa] and flux ends' offsets [m³/s]
        self.segment_ends = [ends[a:b].mean(axis=0) for a, b in zip(self.bounds[:-1], self.bounds[1:], strict=True)]
        self.segment_offsets = [offs[a:b].mean(axis=0) for a, b in zip(self.bounds[:-1], self.bounds[1:], strict=True)]
        self.heat = heat


def _period_steps(sim) -> int:
    period = sim.problem.period_s
    if period is None or not sim.problem.periodic:
        raise ParameterError("start", "periodic", "periodic forcing at both ends (for a periodic state)")
    return sim.numerics.steps(period, "the period of the forcing")


def _matrix_power(a: np.ndarray, n: int) -> np.ndarray:
    """a^n by repeated squaring (no product by the identity, no square beyond the last bit:
    each product costs n³, on a network most of the linearisation's arithmetic)."""
    if n == 0:
        return np.eye(a.shape[0])
    out: np.ndarray | None = None
    while True:
        if n & 1:
            out = a if out is None else out @ a
        n >>= 1
        if not n:
            assert out is not None
            return out
        a = a @ a


def _zeroth_order_jacobian(st: _State, per: _Period, n: int) -> tuple[np.ndarray, tuple, int]:
    """The indices of the linearised unknowns, the LU factors of I − A₃^{N₃} A₂^{N₂} A₁^{N₁}
    (A_k the Jacobian of one step at the k-th segment's mean state with its mean end data, by
    forward differences) and the steps taken."""
    import scipy.linalg  # only a periodic start of the free boundary needs SciPy

    sim = st.sim
    idx = st.linearised
    zeroth = np.arange(st.offsets[0], st.offsets[3])
    total: np.ndarray | None = None
    steps = 0
    for k in range(len(per.segment_means)):
        xbar, e, o = per.segment_means[k], per.segment_ends[k], per.segment_offsets[k]

        def one(x: np.ndarray, memory, e=e, o=o) -> np.ndarray:
            st.set(x, memory)
            sim.step(e, e, o)
            return st.get()[idx]

        # the mean state and its perturbations, their first iterates of p̄ in one batch
        xs = np.repeat(xbar[None], zeroth.size + 1, axis=0)
        xs[1 + np.arange(zeroth.size), zeroth] += JACOBIAN_STEP
        memories = st.start_memories(xs)
        base = one(xbar, memories[0])
        # the zeroth order's columns by forward differences (with the consistent correction's
        # response to them in the same steps); the correction's own columns are the zeroth
        # order's block in its coordinates (module docstring)
        a = np.zeros((idx.size, idx.size))
        for j, i in enumerate(zeroth, start=1):
            a[:, i] = (one(xs[j], memories[j]) - base) / JACOBIAN_STEP
        if st.consistent:
            at, f = st.mirror()
            a[np.ix_(at, at)] = a[np.ix_(zeroth, zeroth)] * f[None, :] / f[:, None]
        power = _matrix_power(a, int(per.bounds[k + 1] - per.bounds[k]))
        total = power if total is None else power @ total
        steps += zeroth.size + 1
    assert total is not None
    lu = scipy.linalg.lu_factor(np.eye(idx.size) - total)
    return idx, lu, steps


def _periodic_heat(st: _State, x: np.ndarray, per: _Period) -> tuple[np.ndarray, np.ndarray]:
    """The exact periodic v_z¹ of the orbit ``per`` stepped from ``x`` (scaled), and its own
    change over a period (round-off): v* = (I − T)⁻¹ f, f = v(T) − T v(0), per cell."""
    nf, nc = st.shape
    assert per.heat is not None
    v0 = st.block(x, 3).reshape(nf, nc).T[:, :, None]
    vt = st.block(per.end, 3).reshape(nf, nc).T[:, :, None]
    f = vt - per.heat @ v0
    vs = np.linalg.solve(np.eye(nf)[None] - per.heat, f)
    left = per.heat @ vs + f - vs
    return vs[:, :, 0].T.ravel(), left[:, :, 0].T.ravel()


def shoot_periodic(sim, tol: float, max_periods: int = 40, segments: int = 1, method: str = "auto") -> ShootingReport:
    """The periodic state of a free-boundary simulation from its current state (the
    expansion's orbit): Newton's method on the one-period map with the linearised Jacobian,
    Anderson-accelerated (module docstring), until the change over one period is below
    ``tol``. Leaves the simulation at step 0 in the best state found (the converged one),
    with the memory of the steps its period started from. Should a segment's mean state not
    be steppable (the linearisation's step fails), the iteration is Anderson on Φ alone, as it
    is by choice beyond :data:`DENSE_UNKNOWNS` (``method``).

    Parameters
    ----------
    sim : FreeBoundary
    tol : float
        Largest change over one period of any block relative to its scale [-].
    max_periods : int
        Periods stepped at most.
    segments : int
        The period's segments linearised, each at its own mean state (module docstring).
    method : str
        "newton-anderson" (the dense linearisation), "anderson" (matrix-free: Anderson
        acceleration of Φ itself, one period an iteration, memory DEPTH state vectors) or
        "auto" (the dense one up to :data:`DENSE_UNKNOWNS` linearised unknowns).
    """
    import scipy.linalg

    if method not in METHODS:
        raise ParameterError("shooting method", method, " or ".join(f'"{m}"' for m in METHODS))

    n = _period_steps(sim)
    st = _State(sim)
    x = st.get()
    per = _Period(st, x, n, record=True, memory=sim.memory(), segments=segments, keep=True)
    keep = per.levels is not None
    fac = st.rescale(per.magnitude)  # the orbit's scales
    x, per.end = x / fac, per.end / fac
    per.segment_means = [m / fac for m in per.segment_means]
    dense = method == "newton-anderson" or (method == "auto" and st.linearised.size <= DENSE_UNKNOWNS)
    idx, lu, jac_steps = st.linearised, None, 0
    if dense:
        try:
            idx, lu, jac_steps = _zeroth_order_jacobian(st, per, n)
        except SimulationError:  # a mean state cannot be stepped: Anderson on Φ alone
            pass
    lo, hi = st.offsets[3], st.offsets[4]
    xs: list[np.ndarray] = []  # the zeroth order's iterates and preconditioned residuals (mixed)
    pgs: list[np.ndarray] = []
    hist: list[float] = []
    best: tuple[float, np.ndarray, tuple, list | None] | None = None
    periods = 1
    while True:
        g = per.end - x
        x0, pg = x[idx], (g[idx] if lu is None else scipy.linalg.lu_solve(lu, g[idx]))
        cand = x
        if st.eps and not st.consistent:  # v_z¹ set to the exact periodic state of the orbit just stepped
            vs, left = _periodic_heat(st, x, per)
            cand = x.copy()
            cand[lo:hi] = vs
            g = g.copy()
            g[lo:hi] = left
        r = st.residual(g)
        hist.append(r)
        if best is None or r < best[0]:
            # its period's levels: unless v_z¹ was replaced, or it is the first (the state
            # returned is its start rescaled, which may differ from it in the last digit)
            best = (r, cand, per.memory_in, per.levels if cand is x and periods > 1 else None)
        if r < tol or periods >= max_periods:
            break
        xs.append(x0)
        pgs.append(pg)
        if len(xs) > DEPTH + 1:
            xs.pop(0)
            pgs.pop(0)
        step = pg
        if len(xs) > 1:
            dg = np.stack([pgs[i + 1] - pgs[i] for i in range(len(pgs) - 1)], axis=1)
            dx = np.stack([xs[i + 1] - xs[i] for i in range(len(xs) - 1)], axis=1)
            gamma, *_ = np.linalg.lstsq(dg, pg, rcond=None)
            step = pg - (dx + dg) @ gamma
        # an iterate the scheme cannot step (a wall driven to collapse) is pulled back halfway
        for _ in range(4):
            nxt = cand.copy()
            nxt[idx] += step
            try:
                per = _Period(st, nxt, n, record=False, memory=per.memory, keep=keep)
                break
            except SimulationError:
                step = 0.5 * step
        else:
            break
        x = nxt
        periods += 1
    assert best is not None
    # with the memory its period started from: a period stepped from it repeats that period's
    # zeroth order, and v_z¹* is periodic for exactly that; the run's first period replays the
    # levels of that period (the same steps again) where they were kept
    st.set(best[1], best[2])
    if best[3] is not None:
        sim.replay(best[3])
    return ShootingReport(
        periods, best[0], best[0] < tol, hist, jac_steps, n, "newton-anderson" if lu is not None else "anderson"
    )


def step_periods(sim, tol: float, max_periods: int = 400) -> ShootingReport:
    """Plain stepping x_{k+1} = Φ(x_k) from the simulation's current state until the change
    over one period is below ``tol`` (the reference shooting is measured against), the
    blocks scaled by their magnitude over the first period as in :func:`shoot_periodic`."""
    n = _period_steps(sim)
    st = _State(sim)
    x = st.get()
    hist: list[float] = []
    memory = sim.memory()
    for k in range(1, max_periods + 1):
        per = _Period(st, x, n, record=k == 1, memory=memory)
        memory = per.memory
        fx = per.end
        if k == 1:
            fac = st.rescale(per.magnitude)
            x, fx = x / fac, fx / fac
        hist.append(st.residual(fx - x))
        x = fx
        if hist[-1] < tol:
            break
    st.set(x, memory)
    return ShootingReport(len(hist), hist[-1], hist[-1] < tol, hist, 0, n, "stepping")
