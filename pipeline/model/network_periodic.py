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
"""

from __future__ import annotations

import numpy as np

from .network_operator import NetworkOperator

__all__ = ["periodic_network_state"]


def periodic_network_state(op: NetworkOperator, n_period: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """η (N_n,) [m], the modal velocities (n_free, N_c) [m/s] and the end states (N_s,) [Pa]
    at level 0 of the periodic orbit of N = ``n_period`` steps."""
    N = int(n_period)
    t = np.arange(N + 1) * op.dt
    p_dir = op.dirichlet_pressures(t)
    p_mid = 0.5 * (p_dir[:-1] + p_dir[1:])
    d = op.flux_offsets(t)
    n_k = N // 2 + 1
    p_hat = np.fft.fft(p_mid, axis=0)[:n_k] / N
    d_hat = np.fft.fft(d, axis=0)[:n_k] / N
    A, B, e, c = op.state_coefficients()
    num = op.num
    na = num.n_active
    eta = np.zeros(num.n_nodes)
    w = np.zeros_like(op.a)
    x = np.zeros(len(op.stateful))
    st_nodes = op.flux_nodes[op.stateful] if op.stateful else np.zeros(0, dtype=int)
    st_rows = op.flux_rows[op.stateful] if op.stateful else np.zeros(0, dtype=int)
    ks = np.arange(n_k)
    if N % 2 == 0:
        ks = ks[ks != N // 2]  # the Nyquist harmonic is zero (module docstring)
    for chunk in np.array_split(ks, max(1, int(np.ceil(ks.size * op.a.size / 2**21)))):
        if chunk.size == 0:
            continue
        weight = np.where(chunk == 0, 1.0, 2.0)
        z = np.exp(2j * np.pi * chunk / N)
        diag, off, vals, a_z, _ = op.harmonic_systems(z)
        rhs = np.zeros((chunk.size, na), dtype=complex)
        rhs[:, op.flux_rows] += d_hat[chunk]
        e_hat = np.where((chunk == 0)[:, None], e[None, :], 0.0)
        if op.stateful:
            rhs[:, st_rows] += c * e_hat / (z[:, None] - A)
        rhs -= op.coupling_rhs(vals, p_hat[chunk])
        p = np.empty((chunk.size, na + num.n_dirichlet), dtype=complex)
        p[:, :na] = op.tree.solve(diag, off, rhs) if op.tree is not None else rhs
        p[:, na:] = p_hat[chunk]
        pn = p[:, num.pid]
        grad = (pn[:, num.right] - pn[:, num.left]) / op.dz
        eta += np.einsum("k,kn->n", weight, pn / a_z).real
        w += np.einsum("k,kic->ic", weight, -op.b[None] * grad[:, None, :] / (z[:, None, None] - op.a[None])).real
        if op.stateful:
            x += np.einsum("k,ks->s", weight, (B * pn[:, st_nodes] + e_hat) / (z[:, None] - A)).real
    # an elastic Dirichlet end holds η = P/C at every level
    for node, _, end in op.dir_ends:
        if op.D[node] == 0.0:
            eta[node] = float(end.pressure(np.array([0.0]))[0]) / op.C[node]
    return eta, w, x
