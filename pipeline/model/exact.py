"""The exact time-periodic solution of the zeroth-order problem (5.1)–(5.2).

For boundary pressures P(t) = Re Σ_n P̂_n e^{i n ω t} every harmonic solves, on (0, L),

    η̂ = p̂ / (C + i ω D),                                   (pressure law (5.2))
    v̂(r) = −p̂'/(iωρ) · [1 − J₀(k r)/J₀(k R)],  k = i^{3/2} α / R,  (Womersley)
    Q̂ = −(π R² p̂'/(iωρ)) F₁₀,   F₁₀ = 1 − 2 J₁(kR)/(kR J₀(kR)),
    p̂'' + κ² p̂ = 0,  κ² = 2ρω² / (R F₁₀ (C + iωD)),          (complex dispersion relation)
    p̂(z) = [P̂₀ sin κ(L−z) + P̂_L sin κz] / sin κL,

and v̂_r follows from (5.5). The mean (n = 0) is steady Poiseuille flow with a linear
pressure. Bessel functions are evaluated exponentially scaled (``jve``) so that large
Womersley numbers do not overflow. μ = 0 gives plug flow (F₁₀ = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import Fluid, Vessel

__all__ = ["PeriodicSolution", "NetworkPeriodicSolution", "womersley_f10"]

_I32 = np.exp(0.75j * np.pi)  # i^{3/2}


def bessel_j1_over_j0(z: complex) -> complex:
    """J₁(z)/J₀(z) by the continued fraction of the ratios r_n = J_n/J_{n−1} =
    1/(2n/z − r_{n+1}), evaluated backward from r_{N+1} = 0 (the ratio of the minimal
    solution of the Bessel recurrence, stable for every complex z); N = |z| + 10|z|^{1/3} + 40
    terms reach round-off (``tests/test_exact.py`` against ``scipy.special.jve``). In pure
    Python: the default resolution needs F₁₀ at startup, and ``scipy.special`` costs
    about a fifth of a second to import."""
    if z == 0:
        return 0j
    n = int(abs(z) + 10.0 * abs(z) ** (1.0 / 3.0)) + 40
    r = 0j
    for k in range(n, 0, -1):
        r = 1.0 / (2.0 * k / z - r)
    return r


def bessel_j1_over_j0_many(z: np.ndarray) -> np.ndarray:
    """:func:`bessel_j1_over_j0` of every element of ``z`` at once (each with its own number
    of terms), for the default resolution's many harmonics and vessels."""
    z = np.asarray(z, dtype=complex)
    out = np.zeros(z.shape, dtype=complex)
    nz = z != 0
    zz = z[nz]
    n = (np.abs(zz) + 10.0 * np.abs(zz) ** (1.0 / 3.0)).astype(int) + 40
    r = np.zeros(zz.shape, dtype=complex)
    for k in range(int(n.max(initial=0)), 0, -1):
        r = np.where(k <= n, 1.0 / (2.0 * k / zz - r), r)
    out[nz] = r
    return out


#: F₁₀ of the Womersley numbers asked for lately (the default resolution of every point of a
#: sweep over the wall asks for the same ones): values by the bytes of α
_F10: dict[bytes, np.ndarray] = {}


def womersley_f10_many(alpha: np.ndarray) -> np.ndarray:
    """:func:`womersley_f10` of every element of ``alpha`` [-] (finite, ≥ 0)."""
    a = np.asarray(alpha, dtype=float)
    key = _f10_key(a)
    if key not in _F10:
        _keep_f10(key, _f10_of(a))
    return _F10[key].copy()


def womersley_f10_rows(alphas: list[np.ndarray]) -> None:
    """Compute :func:`womersley_f10_many` of several arrays of α in one pass (one Bessel
    recurrence over all their elements: each element's value is the same as alone) and keep
    each as that function's answer: a network's defaults ask for every vessel's."""
    arrays = [np.asarray(a, dtype=float) for a in alphas]
    todo = {_f10_key(a): a for a in arrays if _f10_key(a) not in _F10}
    if not todo or len(todo) > _F10_KEPT:
        return
    flat = np.concatenate([a.ravel() for a in todo.values()])
    values = _f10_of(flat)
    start = 0
    for key, a in todo.items():
        _keep_f10(key, values[start : start + a.size].reshape(a.shape))
        start += a.size


#: the most F₁₀ arrays kept
_F10_KEPT = 256


def _f10_key(a: np.ndarray) -> bytes:
    return a.tobytes() + str(a.shape).encode()


def _f10_of(a: np.ndarray) -> np.ndarray:
    lam = _I32 * a
    out = np.zeros(lam.shape, dtype=complex)
    nz = lam != 0
    out[nz] = 1.0 - 2.0 * bessel_j1_over_j0_many(lam[nz]) / lam[nz]
    return out


def _keep_f10(key: bytes, value: np.ndarray) -> None:
    if len(_F10) >= _F10_KEPT:
        _F10.clear()
    _F10[key] = value


def womersley_f10(alpha: float) -> complex:
    """F₁₀(α) = 1 − 2J₁(Λ)/(ΛJ₀(Λ)), Λ = i^{3/2}α: the flow/inviscid-flow ratio [-]."""
    if math.isinf(alpha):
        return 1.0 + 0j
    lam = _I32 * alpha
    if lam == 0:
        return 0j
    return complex(1.0 - 2.0 * bessel_j1_over_j0(lam) / lam)


def _bessel_ratio(order: int, k: complex, r: np.ndarray, R: float) -> np.ndarray:
    """J_order(k r)/J₀(k R), evaluated with exponential scaling."""
    from scipy.special import jve  # only the exact solution's profiles need it

    kr = k * np.asarray(r, dtype=float)
    kR = k * R
    return jve(order, kr) / jve(0, kR) * np.exp(np.abs(kr.imag) - abs(kR.imag))


@dataclass
class _Harmonic:
    omega: float
    A: complex  # p̂(z) = A cos κz + B sin κz
    B: complex
    kappa: complex
    k: complex | None  # radial wavenumber, None for μ = 0
    f10: complex


def _relation(end, side: str, n: int, omega: float, amp: complex) -> tuple[complex, complex, complex]:
    """(a_p, a_q, c) of the end's law a_p p̂ + a_q Q̂ = c for harmonic n (Q̂ towards +z)."""
    if end is None or end.dirichlet:
        return 1.0, 0.0, amp
    z = end.impedance(omega)
    if z is not None:  # p = Z Q_out + P_v (the venous pressure in the mean only)
        sign = 1.0 if side == "outlet" else -1.0
        return 1.0, -sign * z, end.mean_offset_pa() if n == 0 else 0.0
    return 0.0, 1.0, amp  # a prescribed flow


def _amplitudes(end, n_max: int) -> np.ndarray:
    """Complex amplitudes n = 0..n_max of an end's forcing (zeros for a passive end)."""
    out = np.zeros(n_max + 1, dtype=complex)
    if end is None:
        return out
    h = end.harmonics()
    if h is not None:
        a = np.asarray(h[1], dtype=complex)[: n_max + 1]
        out[: a.size] = a
    return out


class PeriodicSolution:
    """The exact periodic state for Fourier forcings of a common frequency.

    Parameters
    ----------
    vessel, fluid : Vessel, Fluid
    frequency_hz : float
        Fundamental frequency [Hz].
    inlet, outlet : array_like of complex, or EndCondition
        Either P̂_n at z = 0 and z = L for n = 0..N [Pa] (prescribed pressures, see
        :meth:`pipeline.model.boundary.FourierPressure.harmonics`), or end conditions
        (:mod:`pipeline.model.ends`) whose forcing is a Fourier series: a pressure, a flow,
        a resistance p = R Q + P_v or a Windkessel p = Z(ω) Q + P_v with
        Z = R1 + R2/(1 + iωR2C). Each harmonic's p̂(z) = A cos κz + B sin κz then satisfies
        the two end laws, and Q̂ = −(πR²F₁₀/(iωρ)) p̂'.
    """

    def __init__(self, vessel: Vessel, fluid: Fluid, frequency_hz: float, inlet, outlet) -> None:
        self.vessel, self.fluid, self.f = vessel, fluid, float(frequency_hz)
        ends = [e if hasattr(e, "dirichlet") else None for e in (inlet, outlet)]
        self.ends = tuple(ends)
        given = zip((inlet, outlet), ends, strict=True)
        arrays = [np.asarray(x, dtype=complex) if e is None else None for x, e in given]
        n = 1 + max(
            [a.size - 1 for a in arrays if a is not None]
            + [len(e.harmonics()[1]) - 1 for e in ends if e is not None and e.harmonics() is not None]
            + [0]
        )
        amps = [
            np.pad(a, (0, n - a.size)) if a is not None else _amplitudes(e, n - 1)
            for a, e in zip(arrays, ends, strict=True)
        ]
        R, L = vessel.radius_m, vessel.length_m
        C, D = vessel.stiffness_pa_m, vessel.damping_pa_s_m
        rho, mu = fluid.density_kg_m3, fluid.viscosity_pa_s
        # the mean: p̄ = A + B z, Q̄ = −G₀ B (Poiseuille, G₀ = πR⁴/(8μ)); inviscid: p̄ = A, Q̄ free
        rows, rhs = [], []
        for side, z, e, a in (("inlet", 0.0, ends[0], amps[0][0]), ("outlet", L, ends[1], amps[1][0])):
            ap, aq, c = _relation(e, side, 0, 0.0, a)
            rows.append([ap, ap * z - aq * math.pi * R**4 / (8 * mu)] if mu > 0 else [ap, aq])
            rhs.append(c)
        mat, vec = np.array(rows, dtype=complex), np.array(rhs, dtype=complex)
        sol = np.linalg.lstsq(mat, vec, rcond=None)[0]  # inviscid, two pressures: Q̄ free, 0
        if np.abs(mat @ sol - vec).max() > 1e-9 * max(1.0, float(np.abs(vec).max())):
            raise ValueError("no steady state: an inviscid fluid under a mean pressure drop")
        if mu > 0:
            self.mean = (float(sol[0].real), float(sol[1].real), -math.pi * R**4 * float(sol[1].real) / (8 * mu))
        else:
            self.mean = (float(sol[0].real), 0.0, float(sol[1].real))
        self.harmonics: list[_Harmonic] = []
        for j in range(1, n):
            if amps[0][j] == 0 and amps[1][j] == 0:
                continue
            w = 2.0 * math.pi * self.f * j
            if mu > 0:
                alpha = R * math.sqrt(w * rho / mu)
                k = _I32 * alpha / R
                f10 = womersley_f10(alpha)
            else:
                k, f10 = None, 1.0 + 0j
            kappa = complex(np.sqrt(2.0 * rho * w * w / (R * f10 * (C + 1j * w * D))))
            g = math.pi * R * R * f10 / (1j * w * rho)  # Q̂ = −g p̂'
            m, b = [], []
            for side, z, e, a in (("inlet", 0.0, ends[0], amps[0][j]), ("outlet", L, ends[1], amps[1][j])):
                ap, aq, c = _relation(e, side, j, w, a)
                cz, sz = np.cos(kappa * z), np.sin(kappa * z)
                m.append([ap * cz + aq * g * kappa * sz, ap * sz - aq * g * kappa * cz])
                b.append(c)
            A, B = np.linalg.solve(np.array(m, dtype=complex), np.array(b, dtype=complex))
            self.harmonics.append(_Harmonic(w, complex(A), complex(B), kappa, k, complex(f10)))

    # -- complex amplitudes at a position z ----------------------------------------------
    def _p_hat(self, h: _Harmonic, z: float):
        c, s = np.cos(h.kappa * z), np.sin(h.kappa * z)
        p = h.A * c + h.B * s
        dp = h.kappa * (-h.A * s + h.B * c)
        return p, dp, -(h.kappa**2) * p

    def _mean(self, z: float):
        a, b, _ = self.mean
        return a + b * z, b

    # -- time series at a position ---------------------------------------------------------
    def at(self, z_m: float, t_s, r_m=None) -> dict[str, np.ndarray]:
        """The exact solution at axial position ``z_m`` [m] and times ``t_s`` [s].

        Returns
        -------
        dict
            ``eta_m``, ``pressure_pa``, ``flow_m3_s`` of shape (n_t,), and if ``r_m`` is
            given, ``vz_m_s`` and ``vr_m_s`` of shape (n_t, n_r).
        """
        t = np.asarray(t_s, dtype=float)
        R = self.vessel.radius_m
        C, D = self.vessel.stiffness_pa_m, self.vessel.damping_pa_s_m
        rho, mu = self.fluid.density_kg_m3, self.fluid.viscosity_pa_s
        pm, dpm = self._mean(z_m)
        out = {
            "eta_m": np.full(t.shape, pm / C),
            "pressure_pa": np.full(t.shape, pm),
            "flow_m3_s": np.full(t.shape, self.mean[2]),
        }
        if r_m is not None:
            r = np.asarray(r_m, dtype=float)
            if mu > 0:
                vz_mean = -dpm * (R * R - r * r) / (4 * mu)
            else:
                vz_mean = np.full(r.shape, self.mean[2] / (math.pi * R * R))
            out["vz_m_s"] = np.tile(vz_mean, (t.size, 1))
            out["vr_m_s"] = np.zeros((t.size, r.size))
        for h in self.harmonics:
            ph = np.exp(1j * h.omega * t)
            p, dp, d2p = self._p_hat(h, z_m)
            eta = p / (C + 1j * h.omega * D)
            q = -math.pi * R * R * dp / (1j * h.omega * rho) * h.f10
            out["eta_m"] += (eta * ph).real
            out["pressure_pa"] += (p * ph).real
            out["flow_m3_s"] += (q * ph).real
            if r_m is not None:
                amp = -1.0 / (1j * h.omega * rho)
                if h.k is None:
                    vz = amp * dp * np.ones_like(r)
                    vr = -0.5 * r * amp * d2p
                else:
                    vz = amp * dp * (1.0 - _bessel_ratio(0, h.k, r, R))
                    # (5.5): r v_r = R iωη̂ + ∫_r^R ξ ∂_z v̂ dξ, in closed form
                    integral = (
                        0.5 * (R * R - r * r)
                        - (R * _bessel_ratio(1, h.k, np.array([R]), R)[0] - r * _bessel_ratio(1, h.k, r, R)) / h.k
                    )
                    with np.errstate(invalid="ignore", divide="ignore"):
                        vr = (R * 1j * h.omega * eta + amp * d2p * integral) / r
                    vr = np.where(r > 0, vr, 0.0)
                out["vz_m_s"] += (np.multiply.outer(ph, vz)).real
                out["vr_m_s"] += (np.multiply.outer(ph, vr)).real
        return out

    def windkessel_pressure_pa(self, t_s) -> np.ndarray:
        """P_c − p_ref of a Windkessel outlet at the times ``t_s`` [Pa]: p(L) − R1 Q(L)."""
        end = self.ends[1]
        if end is None or not end.stateful:
            raise ValueError("the outlet is not a Windkessel")
        at = self.at(self.vessel.length_m, t_s)
        return at["pressure_pa"] - end.proximal_resistance_pa_s_m3 * at["flow_m3_s"]

    def loop_area_pa_m(self, z_m: float) -> float:
        """∮ p dη over one period of the fundamental at ``z_m`` [Pa·m]: Σ_n π n ω_n D |η̂_n|²."""
        C, D = self.vessel.stiffness_pa_m, self.vessel.damping_pa_s_m
        area = 0.0
        for h in self.harmonics:
            p, _, _ = self._p_hat(h, z_m)
            eta = p / (C + 1j * h.omega * D)
            # ∮ p dη = ∫_0^T p η̇ dt = (T/2) Re(p̂ · conj(iωη̂)) = (T/2) ω² D |η̂|², T = 1/f
            area += 0.5 / self.f * h.omega**2 * D * abs(eta) ** 2
        return area

    def wavelength_m(self) -> float:
        """Shortest wavelength 2π/Re κ among the harmonics [m]."""
        return min(2 * math.pi / abs(h.kappa.real) for h in self.harmonics)


def steady_nonlinear(vessel: Vessel, fluid: Fluid, p_in_pa: float, p_out_pa: float, z_m):
    """Exact steady solution of the free-boundary problem (4.17) with the dynamic condition
    p (1 + η/R) = C η of (3.10), the reference for the δ-correction.

    Steady flow makes Q constant and every section a Poiseuille flow of radius
    a = R + η = C R²/(C R − p); then ∫ a⁴ dp = −(8μQ/π) dz integrates in closed form:
    F(p) = C⁴R⁸ / (3 (C R − p)³) is linear in z.

    Returns
    -------
    dict
        ``eta_m`` and ``pressure_pa`` at ``z_m``, and the flow ``flow_m3_s`` (scalar).
    """
    R, L = vessel.radius_m, vessel.length_m
    C, mu = vessel.stiffness_pa_m, fluid.viscosity_pa_s
    if not (max(p_in_pa, p_out_pa) < C * R):
        raise ValueError("pressure too high for the nonlinear law (C R - p must stay positive)")
    z = np.asarray(z_m, dtype=float)

    def F(p):
        return C**4 * R**8 / (3.0 * (C * R - p) ** 3)

    f0, f1 = F(p_in_pa), F(p_out_pa)
    fz = f0 + (f1 - f0) * z / L
    p = C * R - (C**4 * R**8 / (3.0 * fz)) ** (1.0 / 3.0)
    eta = p * R / (C * R - p)
    q = -math.pi * (f1 - f0) / (8.0 * mu * L)
    return {"eta_m": eta, "pressure_pa": p, "flow_m3_s": q}


class NetworkPeriodicSolution:
    """The exact periodic state of the zeroth order on a network of uniform vessels, for
    Fourier forcings of a common frequency: in every vessel and every harmonic the Womersley
    solution p̂(z) = A cos κz + B sin κz, Q̂ = −(πR²F₁₀/(iωρ)) p̂' (the mean: Poiseuille,
    p̄ = A + B z, Q̄ = −πR⁴B/(8μ)), with the root's inlet law, each leaf's outlet law and at
    every junction the pressure continuous and the flow conserved: 2V linear equations for the
    2V constants per harmonic.

    Parameters
    ----------
    problem : NetworkProblem
        Untapered vessels, a viscous fluid, end conditions whose forcing is a Fourier series
        (or passive: resistance, Windkessel).
    """

    def __init__(self, problem) -> None:
        self.problem = problem
        segs = problem.segments
        fl = problem.fluid
        rho, mu = fl.density_kg_m3, fl.viscosity_pa_s
        if mu <= 0:
            raise ValueError("the network's exact solution needs a viscous fluid")
        for s in segs:
            if s.outlet_radius_m not in (None, s.vessel.radius_m) or s.outlet_wall_thickness_m not in (
                None,
                s.vessel.wall_thickness_m,
            ):
                raise ValueError("the network's exact solution needs untapered vessels")
        ends = [(0, "inlet", segs[0].inlet)] + [
            (i, "outlet", s.outlet) for i, s in enumerate(segs) if s.outlet is not None
        ]
        freqs = [e.harmonics()[0] for _, _, e in ends if e.harmonics() is not None]
        self.f = float(freqs[0])
        n = 1 + max([len(e.harmonics()[1]) - 1 for _, _, e in ends if e.harmonics() is not None] + [0])
        amps = {(i, side): _amplitudes(e, n - 1) for i, side, e in ends}
        index = {s.name: i for i, s in enumerate(segs)}
        V = len(segs)
        self.constants: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []  # (ω, A, B, κ) per harmonic
        self._g = []
        for j in range(n):
            w = 2.0 * math.pi * self.f * j
            kap = np.zeros(V, dtype=complex)
            g = np.zeros(V, dtype=complex)
            for i, s in enumerate(segs):
                v = s.vessel
                if j == 0:
                    g[i] = math.pi * v.radius_m**4 / (8 * mu)
                    continue
                alpha = v.radius_m * math.sqrt(w * rho / mu)
                f10 = womersley_f10(alpha)
                kap[i] = complex(
                    np.sqrt(2.0 * rho * w * w / (v.radius_m * f10 * (v.stiffness_pa_m + 1j * w * v.damping_pa_s_m)))
                )
                g[i] = math.pi * v.radius_m**2 * f10 / (1j * w * rho)

            def pq(i: int, z: float, j=j, g=g, kap=kap) -> tuple[np.ndarray, np.ndarray]:
                """Rows of p̂ and Q̂ at z of vessel i in the 2V constants."""
                rp, rq = np.zeros(2 * V, dtype=complex), np.zeros(2 * V, dtype=complex)
                if j == 0:
                    rp[2 * i], rp[2 * i + 1] = 1.0, z
                    rq[2 * i + 1] = -g[i]
                else:
                    k = kap[i]
                    rp[2 * i], rp[2 * i + 1] = np.cos(k * z), np.sin(k * z)
                    rq[2 * i], rq[2 * i + 1] = g[i] * k * np.sin(k * z), -g[i] * k * np.cos(k * z)
                return rp, rq

            rows, rhs = [], []
            for i, side, e in ends:
                z = 0.0 if side == "inlet" else segs[i].vessel.length_m
                ap, aq, c = _relation(e, side, j, w, amps[(i, side)][j])
                rp, rq = pq(i, z)
                rows.append(ap * rp + aq * rq)
                rhs.append(c)
            for s in segs:
                kids = problem.children[s.name]
                if not kids:
                    continue
                i = index[s.name]
                pp, qp = pq(i, s.vessel.length_m)
                qsum = qp.copy()
                for d in kids:
                    pd, qd = pq(index[d], 0.0)
                    rows.append(pp - pd)
                    rhs.append(0.0)
                    qsum = qsum - qd
                rows.append(qsum)
                rhs.append(0.0)
            sol = np.linalg.solve(np.array(rows), np.array(rhs, dtype=complex))
            self.constants.append((w, sol[0::2], sol[1::2], kap))
            self._g.append(g)

    def at(self, name: str, z_m: float, t_s, r_m=None) -> dict[str, np.ndarray]:
        """η [m], p − p_ref [Pa] and Q [m³/s] of vessel ``name`` at z [m] and the times t [s]
        (n_t,), and with ``r_m`` the axial velocity ``vz_m_s`` (n_t, n_r) [m/s] at those radii:
        the Womersley profile v̂ = −p̂'(1 − J₀(kr)/J₀(kR))/(iωρ), k = i^{3/2} α/R (the mean:
        Poiseuille, −p̄'(R² − r²)/(4μ))."""
        i = self.problem.names.index(name)
        v = self.problem.segments[i].vessel
        fl = self.problem.fluid
        R = v.radius_m
        t = np.asarray(t_s, dtype=float)
        p = np.zeros(t.shape)
        q = np.zeros(t.shape)
        eta = np.zeros(t.shape)
        r = None if r_m is None else np.asarray(r_m, dtype=float)
        vz = None if r is None else np.zeros((t.size, r.size))
        for j, ((w, A, B, kap), g) in enumerate(zip(self.constants, self._g, strict=True)):
            if j == 0:
                pm = (A[i] + B[i] * z_m).real
                p += pm
                q += (-g[i] * B[i]).real
                eta += pm / v.stiffness_pa_m
                if vz is not None and r is not None:
                    vz += (-B[i] * (R * R - r * r) / (4.0 * fl.viscosity_pa_s)).real[None]
                continue
            k = kap[i]
            ph = A[i] * np.cos(k * z_m) + B[i] * np.sin(k * z_m)
            qh = g[i] * k * (A[i] * np.sin(k * z_m) - B[i] * np.cos(k * z_m))
            e = np.exp(1j * w * t)
            p += (ph * e).real  # P(t) = Re Σ P̂_n e^{iωt} (FourierPressure.harmonics)
            q += (qh * e).real
            eta += (ph / (v.stiffness_pa_m + 1j * w * v.damping_pa_s_m) * e).real
            if vz is not None and r is not None:
                dp = k * (B[i] * np.cos(k * z_m) - A[i] * np.sin(k * z_m))  # p̂'(z)
                kw = _I32 * math.sqrt(w * fl.density_kg_m3 / fl.viscosity_pa_s)  # k = i^{3/2} α/R [1/m]
                prof = -dp / (1j * w * fl.density_kg_m3) * (1.0 - _bessel_ratio(0, kw, r, R))
                vz += np.multiply.outer(e, prof).real
        out: dict[str, np.ndarray] = {"eta_m": eta, "pressure_pa": p, "flow_m3_s": q}
        if vz is not None:
            out["vz_m_s"] = vz
        return out
