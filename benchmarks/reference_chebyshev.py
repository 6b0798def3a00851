"""A simple, independent solver of the zeroth-order problem (5.1)–(5.2), for benchmarks only.

Written apart from ``pipeline.model`` so that the pipeline's speed is measured against a
plain implementation a researcher would write: Chebyshev collocation in x = (r/R)² (N points,
Gauss–Lobatto, v = 0 at the wall), a staggered second-order grid in z (η at nodes, v in
cells), Crank–Nicolson on the whole system, assembled once as a sparse matrix and factored
once (SuperLU); one sparse solve per step. Elastic wall, pressures given at both ends.

Usage: ``python benchmarks/reference_chebyshev.py CONFIG.toml CYCLES [NZ NX STEPS_PER_CYCLE]``
prints the error of η, p and Q at mid-tube over the last cycle against the exact periodic
solution, relative to their amplitudes (the configuration must hold Fourier pressures).
"""

from __future__ import annotations

import math
import sys
import tomllib

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


def chebyshev(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Lobatto points of [0, 1], the differentiation matrix and Clenshaw–Curtis weights."""
    k = np.arange(n)
    t = np.cos(np.pi * k / (n - 1))  # 1 .. -1
    c = np.where((k == 0) | (k == n - 1), 2.0, 1.0) * (-1.0) ** k
    dt = t[:, None] - t[None, :]
    d = np.outer(c, 1 / c) / (dt + np.eye(n))
    d -= np.diag(d.sum(axis=1))
    x = 0.5 * (1 - t)  # 0 .. 1
    d = -2.0 * d  # d/dx = -2 d/dt
    # Clenshaw–Curtis weights on [-1, 1], then scaled to [0, 1]
    w = np.zeros(n)
    theta = np.pi * k / (n - 1)
    for j in range(n):
        s = 0.0
        for m in range(1, (n - 1) // 2 + 1):
            b = 1.0 if 2 * m == n - 1 else 2.0
            s += b * np.cos(2 * m * theta[j]) / (4 * m * m - 1)
        w[j] = (1 - s) * (1.0 if j in (0, n - 1) else 2.0) / (n - 1)
    return x, d, 0.5 * w


def run(cfg: dict, cycles: int, nz: int, nx: int, spc: int):
    v, f = cfg["vessel"], cfg.get("fluid", {})
    R, L, h, E = v["radius_m"], v["length_m"], v["wall_thickness_m"], v["young_modulus_pa"]
    nu_p = v.get("poisson_ratio", 0.5)
    C = h / R**2 * E / (1 - nu_p**2) * (1 + h**2 / (12 * R**2))
    rho, mu = f.get("density_kg_m3", 1000.0), f.get("viscosity_pa_s", 3.5e-3)
    freq = cfg["inlet"]["frequency_hz"]

    def wave(sec):
        s = cfg[sec]
        a, b = s.get("cos_pa", []), s.get("sin_pa", [])

        def p(t):
            out = s.get("mean_pa", 0.0) * np.ones_like(t)
            pairs = zip(a + [0] * (len(b) - len(a)), b + [0] * (len(a) - len(b)), strict=True)
            for n, (an, bn) in enumerate(pairs, start=1):
                out = out + an * np.cos(2 * np.pi * n * freq * t) + bn * np.sin(2 * np.pi * n * freq * t)
            return out

        return p

    p0, pl = wave("inlet"), wave("outlet")
    x, d, w = chebyshev(nx)
    lap = (4.0 / R**2) * (np.diag(x) @ d @ d + d)  # (1/r)(r v')' in x
    free = np.arange(nx - 1)  # x = 1 (the wall) is the last point: v = 0 there
    lap_f = lap[np.ix_(free, free)]
    qw = math.pi * R * R * w[free]  # Q = 2π∫ r v dr = πR² ∫ v dx
    dz = L / nz
    dt = 1.0 / (freq * spc)
    nv = nx - 1
    n_eta = nz - 1  # interior nodes; end η = P/C
    nvel = nz * nv
    n = nvel + n_eta
    # unknown vector: [v of cell 0, ..., v of cell nz-1, η_1 .. η_{nz-1}]
    eye_v = sp.identity(nv)
    heat = sp.csr_matrix(rho / dt * np.eye(nv) - 0.5 * mu * lap_f)
    heat_b = sp.csr_matrix(rho / dt * np.eye(nv) + 0.5 * mu * lap_f)
    rows_a, rows_b = [], []
    blocks_a = [[None] * (nz + 1) for _ in range(nz + 1)]
    blocks_b = [[None] * (nz + 1) for _ in range(nz + 1)]
    # momentum in cell e: heat v + (C/(2dz)) (η_{e+1} − η_e)^{mid} 1 = ... (p = Cη)
    grad = sp.lil_matrix((nvel, n_eta))
    ones = np.ones(nv)
    for e in range(nz):
        blocks_a[e][e] = heat
        blocks_b[e][e] = heat_b
        if e >= 1:
            grad[e * nv : (e + 1) * nv, e - 1] = (-0.5 * C / dz) * ones[:, None]
        if e <= nz - 2:
            grad[e * nv : (e + 1) * nv, e] = (0.5 * C / dz) * ones[:, None]
    grad = grad.tocsr()
    # mass at interior node j: 2πR dz (η^{n+1} − η^n)/dt = (Q_{j−1} − Q_j)^{mid}
    div = sp.lil_matrix((n_eta, nvel))
    for j in range(n_eta):
        div[j, j * nv : (j + 1) * nv] = -0.5 * qw
        div[j, (j + 1) * nv : (j + 2) * nv] = 0.5 * qw
    div = div.tocsr()
    m_eta = sp.identity(n_eta) * (2 * math.pi * R * dz / dt)
    A = sp.bmat([[sp.block_diag([heat] * nz), grad], [div, m_eta]]).tocsc()
    B = sp.bmat([[sp.block_diag([heat_b] * nz), -grad], [-div, m_eta]]).tocsr()
    del rows_a, rows_b, blocks_a, blocks_b, eye_v
    lu = splu(A)
    # the end pressures enter the first and last cells' gradients
    e_first = np.zeros(n)
    e_first[:nv] = 1.0 / dz  # −(p_1 − P_0)/dz: +P_0/dz
    e_last = np.zeros(n)
    e_last[(nz - 1) * nv : nz * nv] = -1.0 / dz
    state = np.zeros(n)
    steps = cycles * spc
    mid = nz // 2
    out_t, out_eta, out_q, out_p = [], [], [], []
    for k in range(steps):
        t0, t1 = k * dt, (k + 1) * dt
        pm0 = 0.5 * (p0(np.array([t0]))[0] + p0(np.array([t1]))[0])
        pml = 0.5 * (pl(np.array([t0]))[0] + pl(np.array([t1]))[0])
        rhs = B @ state + pm0 * e_first + pml * e_last
        state = lu.solve(rhs)
        if k >= steps - spc:
            vel = state[:nvel].reshape(nz, nv)
            q = vel @ qw
            eta = state[nvel + mid - 1]
            out_t.append(t1)
            out_eta.append(eta)
            out_p.append(C * eta)
            out_q.append(0.5 * (q[mid - 1] + q[mid]))
    return np.array(out_t), np.array(out_eta), np.array(out_p), np.array(out_q), (R, L, C, rho, mu, freq)


def main(argv: list[str]) -> None:
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent.parent))
    cfg = tomllib.loads(open(argv[0]).read())
    cycles = int(argv[1])
    nz, nx, spc = (int(a) for a in argv[2:5]) if len(argv) >= 5 else (64, 21, 200)
    t, eta, p, q, _ = run(cfg, cycles, nz, nx, spc)
    from pipeline.config import load_config
    from pipeline.model.exact import PeriodicSolution

    c = load_config(argv[0])
    ex = PeriodicSolution(
        c.problem.vessel, c.problem.fluid, cfg["inlet"]["frequency_hz"],
        c.problem.inlet.harmonics()[1], c.problem.outlet.harmonics()[1],
    )  # fmt: skip
    e = ex.at(c.problem.vessel.length_m / 2, t)
    errs = {
        "eta": np.abs(eta - e["eta_m"]).max() / np.ptp(e["eta_m"]),
        "pressure": np.abs(p - e["pressure_pa"]).max() / np.ptp(e["pressure_pa"]),
        "flow": np.abs(q - e["flow_m3_s"]).max() / np.ptp(e["flow_m3_s"]),
    }
    print(" ".join(f"{k} {v:.2e}" for k, v in errs.items()))


if __name__ == "__main__":
    main(sys.argv[1:])
