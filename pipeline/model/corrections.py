"""The δ-correction (5.3)–(5.4) and the ε-correction (5.5)–(5.6) as functions of the
zeroth-order solution.

δ-correction
    Expanding the free-boundary problem (4.17), with the dynamic condition
    p (1 + η/R) = C η + D ∂η/∂t of (3.10), around the fixed radius R gives (5.3) with

        s = −(1/(2R)) ∂(η⁰⁰)²/∂t,             (mass source)
        q = −(η⁰⁰/R) p⁰⁰,                      (pressure-law offset, (5.4))
        v⁰¹(R) = g := −η⁰⁰ ∂v⁰⁰/∂r|_R.          (no-slip moved from R + η to R)

    (5.4) written as q = −(η⁰⁰/R)(Cη⁰⁰ + D∂η⁰⁰/∂t) is the paper's formula with the second
    viscous factor read as ∂η⁰⁰/∂t (ERRATA). The wall value is lifted by a function constant
    in r: v⁰¹ = w + g, w(R) = 0, so that the heat equation for w gets the extra uniform
    forcing ρ ∂g/∂t and the flow rate the extra π R² g.

    At the ends the paper prescribes η⁰¹ = 0; since the *total* pressure is prescribed there,
    we default to p⁰¹ = 0 instead (``delta_boundary = "pressure"``), which is the consistent
    expansion of the end condition (see ``docs/model.md`` and the test that shows the
    difference on the exact steady solution of the nonlinear problem).

ε-correction
    v_r¹⁰ of (5.5) and the convective forcing f = −ρ (v_r¹⁰ ∂_r v_z⁰⁰ + v_z⁰⁰ ∂_z v_z⁰⁰).

    Consistent (``"epsilon"``, default): (η¹⁰, p¹⁰, v_z¹⁰) solve the δ-correction's coupled
    system with f in the momentum equation and no other source,

        ∂η¹⁰/∂t + (1/(2πR)) ∂Q¹⁰/∂z = 0,
        ρ ∂v¹⁰/∂t − μ (1/r)∂_r(r ∂_r v¹⁰) = −∂p¹⁰/∂z + f,   v¹⁰(R) = 0,
        p¹⁰ = C η¹⁰ + D ∂η¹⁰/∂t,

    and every end's law without forcing (Q¹⁰ = 0 at a flow end, p¹⁰ = R Q¹⁰ at a
    resistance, an unforced Windkessel; at a pressure end p¹⁰ = 0 or, with
    ``epsilon_boundary = "total"``, the O(ε) part of (3.5), p¹⁰ = −ρ⟨v⁰⁰²⟩/2). So the total
    meets the prescribed flow and conserves mass. The paper's (5.6) (``"epsilon-paper"``) is the
    heat equation alone: averaged over a cycle it is a Poiseuille problem driven by the mean
    of f with no pressure to balance it, and its mean flow is not small on a periodic state.
"""

from __future__ import annotations

import math

import numpy as np

from .axial import AxialGrid
from .coupled import CoupledSystem
from .radial import RadialMesh

__all__ = [
    "radial_velocity_nodes",
    "radial_velocity_cells",
    "convective_source",
    "convective_loads",
    "dynamic_end_pressure",
    "delta_inputs",
    "delta_sources",
]


def radial_velocity_nodes(
    radial: RadialMesh, axial: AxialGrid, vz_full_cells: np.ndarray, deta_dt_interior: np.ndarray
) -> np.ndarray:
    """v_r¹⁰ of (5.5) at the interior axial nodes [m/s].

    v_r(r) = (R ∂η/∂t + ∫_r^R ξ ∂v_z/∂z dξ)/r, with ∂v_z/∂z the centred difference of the two
    neighbouring cells. With ∂η/∂t from the discrete mass equation this satisfies the
    kinematic condition v_r(R) = ∂η/∂t exactly and vanishes on the axis to round-off
    (the discrete mass balance of the node's control volume).

    Parameters
    ----------
    vz_full_cells : ndarray (N_r, N_z)
        Axial velocity at all radial nodes of every cell [m/s].
    deta_dt_interior : ndarray (N_z−1,)
        ∂η/∂t at the interior nodes [m/s].

    Returns
    -------
    ndarray (N_r, N_z−1)
    """
    r = radial.r
    dvz = (vz_full_cells[:, 1:] - vz_full_cells[:, :-1]) / axial.dz
    inner = radial.cumulative_r_integral(dvz)
    outer = inner[-1] - inner  # ∫_r^R
    num = radial.R * deta_dt_interior[None, :] + outer
    vr = np.zeros_like(num)
    vr[1:] = num[1:] / r[1:, None]
    return vr


def radial_velocity_cells(radial: RadialMesh, dvz_dz_cells: np.ndarray) -> np.ndarray:
    """v_r¹⁰ at the cells from v_r = −(1/r)∫_0^r ξ ∂v_z/∂z dξ [m/s].

    Equal to (5.5) wherever the mass equation holds; it needs no ∂η/∂t, which makes it the
    form used inside the source of (5.6).
    """
    inner = radial.cumulative_r_integral(dvz_dz_cells)
    vr = np.zeros_like(inner)
    vr[1:] = -inner[1:] / radial.r[1:, None]
    return vr


def convective_source(radial: RadialMesh, axial: AxialGrid, vz_full_cells: np.ndarray, rho: float) -> np.ndarray:
    """Load vector of the right-hand side of (5.6) in every cell [Pa·m].

    f = −ρ (v_r ∂v_z/∂r + v_z ∂v_z/∂z) at the radial nodes, loaded with the consistent mass
    matrix (∫ f φ_i r dr of its P1 interpolant).

    Parameters
    ----------
    vz_full_cells : ndarray (N_r, N_z) or (N_r, L, N_z)
        v_z⁰⁰ at all radial nodes of every cell [m/s], optionally at L time levels.

    Returns
    -------
    ndarray (n_free, N_z) or (n_free, L, N_z), Fortran order for one level.
    """
    shape = vz_full_cells.shape
    dz = axial.cell_derivative(vz_full_cells).reshape(shape[0], -1)
    vz = vz_full_cells.reshape(shape[0], -1)
    vr = radial_velocity_cells(radial, dz)
    dr = radial.gradient_nodes(vz)
    f = -rho * (vr * dr + vz * dz)
    load = radial.full_mass_matvec(f).reshape((radial.n_free,) + shape[1:])
    return np.asfortranarray(load) if len(shape) == 2 else load


def convective_loads(radial: RadialMesh, axial: AxialGrid, vel_levels: np.ndarray, rho: float) -> np.ndarray:
    """The ε-correction's loads at t^{i+1/2} for the K steps between L = K+1 levels [Pa·m].

    Parameters
    ----------
    vel_levels : ndarray (n_free, L, N_z)
        v_z⁰⁰ at the free radial nodes at the levels [m/s].

    Returns
    -------
    ndarray (K, n_free, N_z): the mean of :func:`convective_source` at the two levels of a step.
    """
    f = convective_source(radial, axial, radial.full(vel_levels), rho)
    return np.ascontiguousarray(np.moveaxis(0.5 * (f[:, :-1] + f[:, 1:]), 1, 0))


def dynamic_end_pressure(radial: RadialMesh, vel_levels: np.ndarray, rho: float) -> np.ndarray:
    """−ρ⟨v_z⁰⁰²⟩/2 at the two end nodes at L levels [Pa], (L, 2): the O(ε) part of the
    pressure where (3.5) prescribes the dynamic pressure p + ρ v_z²/2.

    ⟨v²⟩ = (2/R²)∫₀ᴿ v² r dr of the profile extrapolated to the end node from its two
    nearest cells (as the end flows at a pressure end), integrated with the radial mass matrix.

    Parameters
    ----------
    vel_levels : ndarray (n_free, L, N_z)
        v_z⁰⁰ at the free radial nodes [m/s].
    """
    ends = np.stack(
        [1.5 * vel_levels[:, :, 0] - 0.5 * vel_levels[:, :, 1], 1.5 * vel_levels[:, :, -1] - 0.5 * vel_levels[:, :, -2]]
        if vel_levels.shape[2] > 1
        else [vel_levels[:, :, 0], vel_levels[:, :, 0]],
        axis=-1,
    )  # (n_free, L, 2)
    flat = ends.reshape(ends.shape[0], -1)
    mean_sq = 2.0 * np.sum(flat * radial.combination(1.0, 0.0).matvec(flat), axis=0) / radial.R**2
    return -0.5 * rho * mean_sq.reshape(ends.shape[1], 2)


def delta_inputs(
    system: CoupledSystem,
    eta: np.ndarray,
    vel: np.ndarray,
    pressure: np.ndarray,
    grad: np.ndarray,
    pressure_law: str = "deformed",
) -> tuple[np.ndarray, np.ndarray]:
    """The data of the δ-correction taken from the zeroth-order solution, at L levels.

    g = −η⁰⁰ ∂v⁰⁰/∂r|_R, the wall value of v⁰¹ moved from R + η to R (η averaged to the
    cells), and q = −(η⁰⁰/R) p⁰⁰, the pressure-law offset of (5.4) that the factor (1 + η/R)
    of the dynamic condition (3.10) brings (``pressure_law = "deformed"``); with the law
    linear in η (``"linear"``: p = C0 η + D0 ∂η/∂t exactly, as 1D benchmarks write it) q = 0.

    Parameters
    ----------
    eta : ndarray (L, N_z+1)
        η⁰⁰ [m].
    vel : ndarray (n_free, L·N_z)
        v_z⁰⁰ profiles, level-major columns [m/s].
    pressure, grad : ndarray (L, N_z+1), (L, N_z)
        p⁰⁰ [Pa] and its cell gradient [Pa/m].

    Returns
    -------
    g : ndarray (L, N_z) [m/s]
    q : ndarray (L, N_z+1) [Pa]
    """
    eta_c = 0.5 * (eta[:, :-1] + eta[:, 1:])
    shear = system.wall_shear_rate(vel, grad.ravel()).reshape(eta_c.shape)
    q = -eta * pressure / system.R if pressure_law == "deformed" else np.zeros_like(eta)
    return -eta_c * shear, q


def delta_sources(
    g: np.ndarray, q: np.ndarray, eta: np.ndarray, radius_m: float, rho: float, dt_s: float, midpoint: bool
) -> dict[str, np.ndarray]:
    """Sources of the δ-correction (5.3) for the L−1 steps between L levels.

    Parameters
    ----------
    g, q, eta : ndarray (L, ...)
        Wall value [m/s], pressure offset [Pa] and η⁰⁰ [m] at the levels
        (:func:`delta_inputs`).
    midpoint : bool
        Values at t^{n+1/2} (Crank–Nicolson) or at t^{n+1} (Douglas–Rachford).

    Returns
    -------
    dict with ``q_new``, ``q_mid`` [Pa], ``s_mid`` [m/s] (−∂(η⁰⁰)²/∂t/(2R) as a difference
    quotient), ``e_mid`` [Pa/m] (ρ ∂g/∂t, the forcing of the lifting) and ``flux_mid``
    [m³/s] (π R² g), each with first axis = step.
    """

    def mid(a):
        return 0.5 * (a[:-1] + a[1:]) if midpoint else a[1:]

    return {
        "q_new": q[1:],
        "q_mid": mid(q),
        "s_mid": -(eta[1:] ** 2 - eta[:-1] ** 2) / (2.0 * radius_m * dt_s),
        "e_mid": rho * (g[1:] - g[:-1]) / dt_s,
        "flux_mid": math.pi * radius_m**2 * mid(g),
    }
