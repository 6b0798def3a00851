"""The periodic state of a nonlinear run by shooting: Anderson acceleration on the
one-period map.

For periodic forcing of period T = N Δt, the periodic state is the fixed point of the map
Φ: x(0) ↦ x(T) of N steps of the scheme. The expansion's map is linear and its fixed point
is solved directly (:mod:`pipeline.model.periodic`); the free-boundary problem (4.17) is
not, and stepping it from the expansion's orbit converges only as fast as its slowest
transient decays (the mean flow's viscous time, tens of cycles in the latex tube). Anderson
acceleration of depth m (Walker & Ni, SIAM J. Numer. Anal. 49(4), 2011, "Anderson
acceleration for fixed-point iterations", Alg. AA with mixing β = 1) mixes the last m
residuals g_k = Φ(x_k) − x_k:

    γ = argmin ‖g_k − ΔG γ‖₂,   x_{k+1} = Φ(x_k) − (ΔX + ΔG) γ,

ΔX, ΔG the differences of the last m iterates and residuals. Every evaluation of Φ costs one
stepped period: the count of periods is the cost, reported with the residual. The iterates
are scaled per block (η, v_z, the end states, v_z¹ of the ε-correction: each divided by its
largest magnitude in the starting state) so that the least-squares problem weighs them alike.

The residual of a state is the largest change over one period of each block relative to
that block's scale, the measure the run's ``periodic_tolerance`` applies to the probes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ShootingReport", "shoot_periodic", "step_periods"]


@dataclass
class ShootingReport:
    """What a periodic solve cost and reached.

    Attributes
    ----------
    periods : int
        Periods stepped (evaluations of the one-period map).
    residual : float
        The last state's change over one period, per block relative to its scale [-].
    converged : bool
        Whether ``residual`` is below the tolerance.
    history : list of float
        The residual after every period.
    """

    periods: int
    residual: float
    converged: bool
    history: list[float] = field(default_factory=list)


class _State:
    """The state of a simulation at the start of a period as one scaled vector."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.nf = sim.state0.vel.shape[0]
        self.shape = sim.state0.vel.shape
        self.eps = bool(getattr(sim, "epsilon", False))
        parts = self._parts()
        self.sizes = [p.size for p in parts]
        self.scales = np.array([max(float(np.max(np.abs(p))), 1e-300) if p.size else 1.0 for p in parts])

    def _parts(self) -> list[np.ndarray]:
        s = self.sim
        parts = [np.asarray(s.state0.eta, float).ravel(), np.asarray(s.state0.vel, float).ravel()]
        parts.append(np.asarray(s.state0.ends, float).ravel())
        parts.append(np.asarray(s.v10, float).ravel() if self.eps else np.zeros(0))
        return parts

    def get(self) -> np.ndarray:
        """The current state, scaled."""
        return np.concatenate([p / sc for p, sc in zip(self._parts(), self.scales, strict=True)])

    def blocks(self, x: np.ndarray) -> list[np.ndarray]:
        out, i = [], 0
        for n in self.sizes:
            out.append(x[i : i + n])
            i += n
        return out

    def set(self, x: np.ndarray) -> None:
        """Put the simulation at step 0 in the (scaled) state ``x``."""
        eta, vel, ends, v10 = (b * sc for b, sc in zip(self.blocks(x), self.scales, strict=True))
        s = self.sim
        s.n = 0
        s.set_state(eta, vel.reshape(self.shape), ends)
        if self.eps:
            s.v10 = np.asfortranarray(v10.reshape(self.shape))

    def residual(self, g: np.ndarray) -> float:
        """The largest change of any block relative to its scale (g is scaled already)."""
        return max((float(np.max(np.abs(b))) for b in self.blocks(g) if b.size), default=0.0)


def _period_map(st: _State, x: np.ndarray, n_period: int) -> np.ndarray:
    """Φ(x): N steps from the scaled state x at t = 0, the scaled state at t = T."""
    st.set(x)
    for _ in st.sim.advance(n_period):
        pass
    return st.get()


def _period_steps(sim) -> int:
    period = sim.problem.period_s
    if period is None or not sim.problem.periodic:
        from .errors import ParameterError

        raise ParameterError("start", "periodic", "periodic forcing at both ends (for a periodic state)")
    return sim.numerics.steps(period, "the period of the forcing")


def step_periods(sim, tol: float, max_periods: int = 400) -> ShootingReport:
    """Plain stepping x_{k+1} = Φ(x_k) from the simulation's current state until the change
    over one period is below ``tol`` (the reference shooting is measured against)."""
    n = _period_steps(sim)
    st = _State(sim)
    x = st.get()
    hist: list[float] = []
    for k in range(1, max_periods + 1):
        fx = _period_map(st, x, n)
        hist.append(st.residual(fx - x))
        x = fx
        if hist[-1] < tol:
            st.set(x)
            return ShootingReport(k, hist[-1], True, hist)
    st.set(x)
    return ShootingReport(max_periods, hist[-1], False, hist)


def shoot_periodic(sim, tol: float, depth: int = 6, max_periods: int = 60) -> ShootingReport:
    """Anderson acceleration of the one-period map from the simulation's current state (for
    the free-boundary formulation: the expansion's orbit), until the change over one period
    is below ``tol``. Leaves the simulation at step 0 in the last state evaluated whose
    residual is reported (the image Φ(x) of the best iterate: one more period than the
    iterate itself, so at least as periodic)."""
    n = _period_steps(sim)
    st = _State(sim)
    x = st.get()
    xs: list[np.ndarray] = []
    gs: list[np.ndarray] = []
    hist: list[float] = []
    best: tuple[float, np.ndarray] | None = None
    for k in range(1, max_periods + 1):
        fx = _period_map(st, x, n)
        g = fx - x
        r = st.residual(g)
        hist.append(r)
        if best is None or r < best[0]:
            best = (r, fx)
        if r < tol:
            st.set(fx)
            return ShootingReport(k, r, True, hist)
        xs.append(x)
        gs.append(g)
        if len(xs) > depth + 1:
            xs.pop(0)
            gs.pop(0)
        if len(xs) == 1:
            x = fx
            continue
        dg = np.stack([gs[i + 1] - gs[i] for i in range(len(gs) - 1)], axis=1)
        dx = np.stack([xs[i + 1] - xs[i] for i in range(len(xs) - 1)], axis=1)
        gamma, *_ = np.linalg.lstsq(dg, g, rcond=None)
        x = fx - (dx + dg) @ gamma
    assert best is not None
    st.set(best[1])
    return ShootingReport(max_periods, best[0], False, hist)
