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
(:meth:`~pipeline.model.network_operator.NetworkOperator.harmonic_terms`).

The Nyquist harmonic (z = −1, N even) is zero: every datum of a Crank–Nicolson step is the
mean of two consecutive levels (the mid-step Dirichlet pressure, the θ-point flow of a flow
end) or a constant (the resistances' and Windkessels' offsets), and (1 + z) = 0 there. The
homogeneous system's zero is its orbit (the only one with a viscoelastic wall; with an
elastic wall the undamped ±1 mode of the algebraic wall law makes it the one without that
mode), which is also where the elastic wall's a_z vanishes.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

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
    for k in range(n_k):
        if N % 2 == 0 and k == N // 2:
            continue  # the Nyquist harmonic is zero (module docstring)
        weight = 1.0 if k == 0 else 2.0
        z = np.exp(2j * np.pi * k / N)
        node, cell, ends, a_z = op.harmonic_terms(z)
        mat, coupling = op.harmonic_matrix(node, cell, ends)
        rhs = np.zeros(na, dtype=complex)
        rhs[op.flux_rows] += d_hat[k]
        e_hat = e if k == 0 else np.zeros_like(e)
        if op.stateful:
            rhs[st_rows] += c * e_hat / (z - A)
        if num.n_dirichlet:
            rhs -= coupling @ p_hat[k]
        p = np.empty(na + num.n_dirichlet, dtype=complex)
        p[:na] = spla.splu(mat, permc_spec="MMD_AT_PLUS_A").solve(rhs) if na else rhs
        p[na:] = p_hat[k]
        pn = p[num.pid]
        grad = (pn[num.right] - pn[num.left]) / op.dz
        eta += weight * (pn / a_z).real
        w += weight * (-op.b * grad / (z - op.a)).real
        if op.stateful:
            x += weight * ((B * pn[st_nodes] + e_hat) / (z - A)).real
    # an elastic Dirichlet end holds η = P/C at every level
    for node, _, end in op.dir_ends:
        if op.D[node] == 0.0:
            eta[node] = float(end.pressure(np.array([0.0]))[0]) / op.C[node]
    return eta, w, x
