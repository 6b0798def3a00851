"""Physical parameters of the vessel and the fluid, and the quantities derived from them.

Everything is in SI units. The wall law is the viscoelastic cylindrical Koiter shell of
Čanić et al. (2006), §2; the reduced model of §4–§5 uses only its leading-order part, the
pressure law (5.2), whose coefficients are ``C0`` and ``D0`` of (2.15).

Conventions the paper leaves open (see ``docs/model.md``):

* ``wall_viscosity_pa_s`` is the *viscous modulus* ``h·C_v/R`` [Pa·s] as Table 4.1 and §8
  quote it, so ``C_v = wall_viscosity_pa_s · R / h``.
* The viscous counterpart ``D_v`` of (2.13) is not reported anywhere in the paper; we assume
  the viscous Lamé constants stand in the same ratio as the elastic ones, ``D_v = σ·C_v``
  (exactly as ``Eσ/(1−σ²)`` relates to ``E/(1−σ²)``). Only ``D1`` depends on it, and ``D1``
  does not enter the reduced model.
* Pressures inside the reduced model are measured from the reference pressure ``p_ref``;
  ``p_ref`` enters the stiffness only through the prestress term ``p_ref/R`` of ``C0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError

__all__ = ["Vessel", "SegmentVessel", "Fluid", "ShellCoefficients"]


# The range of every parameter the model accepts: far wider than arteries and bench tubes
# (mm to cm, kPa to MPa, water to glycerol), narrow enough that the model's scales stay
# representable in double precision (a radius of 1e300 m overflows C0 R⁴ ...).
MAX_RADIUS_M = 1.0
MAX_LENGTH_M = 1000.0
MIN_MODULUS_PA, MAX_MODULUS_PA = 1.0, 1e12
MAX_DENSITY_KG_M3 = 1e5
MAX_VISCOSITY_PA_S = 1e4
MAX_WALL_VISCOSITY_PA_S = 1e9
MAX_PRESSURE_PA = 1e8


def _bending_factor(h: float, R: float) -> float:
    """1 + h²/(12R²) of a wall of thickness h and radius R [m] (:attr:`Vessel.bending_factor`)."""
    return 1.0 + h**2 / (12.0 * R**2)


def _cv(wall_viscosity_pa_s: float, R: float, h: float) -> float:
    """C_v of (2.13) of a wall of radius R and thickness h [m] (:attr:`Vessel.cv_pa_s`)."""
    return wall_viscosity_pa_s * R / h


def _require(name: str, value: float, ok: bool, expected: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
        raise ParameterError(name, value, expected)


@dataclass(frozen=True)
class ShellCoefficients:
    """Coefficients of the viscoelastic Koiter shell equation (2.14), defined in (2.15).

    Attributes
    ----------
    C0 : float
        Membrane stiffness with bending and prestress corrections [Pa/m].
    C1 : float
        Coefficient of −∂²η/∂z² [Pa·m].
    C2 : float
        Bending coefficient of ∂⁴η/∂z⁴ [Pa·m³].
    D0 : float
        Viscous coefficient of ∂η/∂t [Pa·s/m].
    D1 : float
        Coefficient of −∂³η/∂t∂z² [Pa·s·m].
    D2 : float
        Coefficient of ∂⁵η/∂t∂z⁴ [Pa·s·m³].
    """

    C0: float
    C1: float
    C2: float
    D0: float
    D1: float
    D2: float


@dataclass(frozen=True)
class Vessel:
    """A straight cylindrical vessel whose wall is a viscoelastic Koiter shell (§2).

    Parameters
    ----------
    radius_m : float
        Reference radius R of the middle surface [m], > 0.
    length_m : float
        Length L of the segment [m], > 0.
    wall_thickness_m : float
        Wall thickness h [m], > 0 and < 2R.
    young_modulus_pa : float
        Young's modulus E [Pa], > 0.
    poisson_ratio : float
        Poisson ratio σ [-], in (−1, 0.5].
    wall_density_kg_m3 : float
        Wall density ρ_W [kg/m³], > 0. It does not enter the reduced model (5.1)–(5.6).
    wall_viscosity_pa_s : float
        Viscous modulus h·C_v/R [Pa·s] as Table 4.1 quotes it, >= 0.
    reference_pressure_pa : float
        Reference (prestress) pressure p_ref [Pa], >= 0.
    prestress_term : bool
        Whether C0 carries the prestress term p_ref/R of (2.15) and (5.2) (default, the
        paper's law). False gives p − p_ref = (hE/(R²(1−σ²)))(1 + h²/12R²) η + D0 ∂η/∂t, a
        tube law referenced at p_ref without prestress (e.g. at diastole, as 1D benchmarks
        use). Set by ``[model] prestress_term`` in a configuration.
    """

    radius_m: float
    length_m: float
    wall_thickness_m: float
    young_modulus_pa: float
    poisson_ratio: float = 0.5
    wall_density_kg_m3: float = 1100.0
    wall_viscosity_pa_s: float = 0.0
    reference_pressure_pa: float = 0.0
    prestress_term: bool = True

    def __post_init__(self) -> None:
        _require("radius_m", self.radius_m, 0 < self.radius_m <= MAX_RADIUS_M, f"a radius in (0, {MAX_RADIUS_M:g}] m")
        self._check_length()
        _require(
            "wall_thickness_m",
            self.wall_thickness_m,
            0 < self.wall_thickness_m < 2 * self.radius_m,
            "a thickness > 0 m and below the diameter",
        )
        _require(
            "young_modulus_pa",
            self.young_modulus_pa,
            MIN_MODULUS_PA <= self.young_modulus_pa <= MAX_MODULUS_PA,
            f"a modulus in [{MIN_MODULUS_PA:g}, {MAX_MODULUS_PA:g}] Pa",
        )
        _require("poisson_ratio", self.poisson_ratio, -1.0 < self.poisson_ratio <= 0.5, "a Poisson ratio in (-1, 0.5]")
        _require(
            "wall_density_kg_m3",
            self.wall_density_kg_m3,
            0 < self.wall_density_kg_m3 <= MAX_DENSITY_KG_M3,
            f"a density in (0, {MAX_DENSITY_KG_M3:g}] kg/m^3",
        )
        _require(
            "wall_viscosity_pa_s",
            self.wall_viscosity_pa_s,
            0 <= self.wall_viscosity_pa_s <= MAX_WALL_VISCOSITY_PA_S,
            f"a viscous modulus in [0, {MAX_WALL_VISCOSITY_PA_S:g}] Pa*s",
        )
        _require(
            "reference_pressure_pa",
            self.reference_pressure_pa,
            0 <= self.reference_pressure_pa <= MAX_PRESSURE_PA,
            f"a reference pressure in [0, {MAX_PRESSURE_PA:g}] Pa",
        )
        if not isinstance(self.prestress_term, bool):
            raise ParameterError("prestress_term", self.prestress_term, "true or false")

    def _check_length(self) -> None:
        _require(
            "length_m",
            self.length_m,
            self.radius_m <= self.length_m <= MAX_LENGTH_M,
            f"a length of at least the radius ({self.radius_m:g} m: the model is for slender tubes) and at most "
            f"{MAX_LENGTH_M:g} m",
        )

    # -- the shell (2.13)–(2.15) -------------------------------------------------------
    @property
    def bending_factor(self) -> float:
        """The bending correction 1 + h²/(12R²) of (2.15) and (5.2) [-]."""
        return _bending_factor(self.wall_thickness_m, self.radius_m)

    @property
    def membrane_stiffness_pa(self) -> float:
        """hE/(R(1−σ²)) + p_ref, the stiffness that sets the scales (4.1)–(4.3) [Pa] (p_ref
        only with the prestress term)."""
        h, R, E, s = self.wall_thickness_m, self.radius_m, self.young_modulus_pa, self.poisson_ratio
        return h * E / (R * (1.0 - s * s)) + (self.reference_pressure_pa if self.prestress_term else 0.0)

    @property
    def cv_pa_s(self) -> float:
        """C_v of (2.13) from the viscous modulus: C_v = (h C_v / R)·R/h [Pa·s]."""
        return _cv(self.wall_viscosity_pa_s, self.radius_m, self.wall_thickness_m)

    @property
    def dv_pa_s(self) -> float:
        """D_v of (2.13) [Pa·s], assumed σ·C_v (not reported in the paper)."""
        return self.poisson_ratio * self.cv_pa_s

    @property
    def shell(self) -> ShellCoefficients:
        """The six coefficients of (2.15)."""
        return self.shell_at(self.radius_m, self.wall_thickness_m)

    def shell_at(self, radius_m: float, wall_thickness_m: float) -> ShellCoefficients:
        """The six coefficients of (2.15) of this wall at another radius [m] and thickness [m]
        (a taper's cross-sections: the same numbers as the vessel with those two replaced,
        without building and checking one per node)."""
        h, R, E, s = wall_thickness_m, radius_m, self.young_modulus_pa, self.poisson_ratio
        e_eff = E / (1.0 - s * s)
        b = h**3 / 12.0
        bending = _bending_factor(h, R)
        cv = _cv(self.wall_viscosity_pa_s, R, h)
        prestress = self.reference_pressure_pa / R if self.prestress_term else 0.0
        return ShellCoefficients(
            C0=h / R**2 * e_eff * bending + prestress,
            C1=2.0 * b / R**2 * e_eff * s,
            C2=b * e_eff,
            D0=h / R**2 * cv * bending,
            D1=2.0 * b / R**2 * (s * cv),
            D2=b * cv,
        )

    @property
    def stiffness_pa_m(self) -> float:
        """C = C0 of (2.15): the elastic coefficient of the pressure law (5.2) [Pa/m]."""
        return self.shell.C0

    @property
    def damping_pa_s_m(self) -> float:
        """D = D0 of (2.15): the viscous coefficient of the pressure law (5.2) [Pa·s/m]."""
        return self.shell.D0

    def pressure_pa(self, eta_m, deta_dt_m_s):
        """The zeroth-order pressure law (5.2): p − p_ref = C η + D ∂η/∂t [Pa].

        Parameters
        ----------
        eta_m : float or ndarray
            Radial displacement η^{0,0} [m].
        deta_dt_m_s : float or ndarray
            Its time derivative [m/s].
        """
        return self.stiffness_pa_m * eta_m + self.damping_pa_s_m * deta_dt_m_s

    @property
    def aspect_ratio(self) -> float:
        """ε = R/L [-] (§4)."""
        return self.radius_m / self.length_m


@dataclass(frozen=True)
class Fluid:
    """A Newtonian incompressible fluid.

    Parameters
    ----------
    density_kg_m3 : float
        Density ρ_F [kg/m³], > 0.
    viscosity_pa_s : float
        Dynamic viscosity μ_F [Pa·s], >= 0 (0 gives the inviscid limit of Fig. 5.1).
    """

    density_kg_m3: float = 1000.0
    viscosity_pa_s: float = 3.5e-3

    def __post_init__(self) -> None:
        _require(
            "density_kg_m3",
            self.density_kg_m3,
            0 < self.density_kg_m3 <= MAX_DENSITY_KG_M3,
            f"a density in (0, {MAX_DENSITY_KG_M3:g}] kg/m^3",
        )
        _require(
            "viscosity_pa_s",
            self.viscosity_pa_s,
            0 <= self.viscosity_pa_s <= MAX_VISCOSITY_PA_S,
            f"a viscosity in [0, {MAX_VISCOSITY_PA_S:g}] Pa*s",
        )

    @property
    def kinematic_viscosity_m2_s(self) -> float:
        """ν = μ/ρ [m²/s]."""
        return self.viscosity_pa_s / self.density_kg_m3


# -- derived scales of §3–§4 -------------------------------------------------------------
def wave_speed_m_s(vessel: Vessel, fluid: Fluid) -> float:
    """Inviscid, elastic pulse-wave speed c = sqrt(R·C0/(2ρ_F)) of the reduced model [m/s].

    It is ω·L with ω of (3.21), and the speed of the wave equation (6.1) with D = μ = 0.
    """
    return math.sqrt(vessel.radius_m * vessel.stiffness_pa_m / (2.0 * fluid.density_kg_m3))


def omega_energy_1_s(vessel: Vessel, fluid: Fluid) -> float:
    """Characteristic frequency (3.21): ω = (1/L)·sqrt(R·C0/(2ρ_F)) [1/s]."""
    return wave_speed_m_s(vessel, fluid) / vessel.length_m


def omega_scaling_1_s(vessel: Vessel, fluid: Fluid) -> float:
    """Characteristic frequency (4.3): ω = (1/L)·sqrt((hE/(R(1−σ²)) + p_ref)/ρ_F) [1/s].

    It differs from (3.21) by about √2; §4's scalings (Sh_0, Re_0) use this one.
    """
    return math.sqrt(vessel.membrane_stiffness_pa / fluid.density_kg_m3) / vessel.length_m


def velocity_scale_m_s(vessel: Vessel, fluid: Fluid, pressure_scale_pa: float) -> float:
    """V of (4.1): 2V = 𝒫/sqrt(ρ_F)·(hE/(R(1−σ²)) + p_ref)^(−1/2) [m/s].

    Parameters
    ----------
    pressure_scale_pa : float
        The pressure-data scale 𝒫 of (3.22) [Pa]; in practice the largest boundary pressure.
    """
    return pressure_scale_pa / (2.0 * math.sqrt(fluid.density_kg_m3 * vessel.membrane_stiffness_pa))


def displacement_ratio(vessel: Vessel, pressure_scale_pa: float) -> float:
    """δ = Ξ/R with 2Ξ = 𝒫R(hE/(R(1−σ²)) + p_ref)^(−1) of (4.2) [-]."""
    return pressure_scale_pa / (2.0 * vessel.membrane_stiffness_pa)


def reynolds_0(vessel: Vessel, fluid: Fluid, pressure_scale_pa: float) -> float:
    """Re_0 = ρ_F R V/μ_F of (4.11) [-] (infinite for an inviscid fluid)."""
    if fluid.viscosity_pa_s == 0:
        return math.inf
    v = velocity_scale_m_s(vessel, fluid, pressure_scale_pa)
    return fluid.density_kg_m3 * vessel.radius_m * v / fluid.viscosity_pa_s


def strouhal_0(vessel: Vessel, fluid: Fluid, pressure_scale_pa: float) -> float:
    """Sh_0 = ε·Sh = ε·Lω/V = Rω/V with ω of (4.3) [-] (see ERRATA on (4.11))."""
    v = velocity_scale_m_s(vessel, fluid, pressure_scale_pa)
    return vessel.radius_m * omega_scaling_1_s(vessel, fluid) / v


def womersley_number(vessel: Vessel, fluid: Fluid, frequency_hz: float) -> float:
    """α = R·sqrt(2πf·ρ_F/μ_F) [-] for a forcing of frequency f [Hz] (infinite if μ_F = 0)."""
    if fluid.viscosity_pa_s == 0:
        return math.inf
    return vessel.radius_m * math.sqrt(2.0 * math.pi * frequency_hz / fluid.kinematic_viscosity_m2_s)


@dataclass(frozen=True)
class SegmentVessel(Vessel):
    """A vessel that is a segment of a network: it may be shorter than its radius. The
    expansion asks for a slender tube, R much smaller than the axial length over which the
    solution varies (a wavelength, the path through the tree); a junction is not such a
    length, and networks (ADAN56's aortic arch) cut their paths into short segments."""

    def _check_length(self) -> None:
        _require("length_m", self.length_m, 0 < self.length_m <= MAX_LENGTH_M, f"a length in (0, {MAX_LENGTH_M:g}] m")
