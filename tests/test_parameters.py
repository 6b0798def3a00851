"""Derived quantities of the wall and the scales of §3–§4, against independent arithmetic."""

import math

import pytest
from helpers import fluid, vessel

from pipeline.model import ParameterError, Vessel
from pipeline.model import parameters as par


def test_shell_coefficients_match_the_static_shell_equation_2_5():
    # (2.5) with eta_r'''' = eta_r'' = 0 gives the coefficient of eta: C0 of (2.15)
    v = vessel(reference_pressure_pa=1000.0, poisson_ratio=0.45)
    h, R, E, s, pr = 0.0009, 0.011, 1.0587e6, 0.45, 1000.0
    c0_from_2_5 = (h * E / (R * (1 - s**2)) + pr) / R + h**3 * E / (12 * (1 - s**2)) / R**4
    assert v.shell.C0 == pytest.approx(c0_from_2_5, rel=1e-14)
    assert v.shell.C1 == pytest.approx(h**3 * E / (12 * (1 - s**2)) * 2 * s / R**2, rel=1e-14)
    assert v.shell.C2 == pytest.approx(h**3 * E / (12 * (1 - s**2)), rel=1e-14)


def test_viscous_coefficients_follow_the_quoted_viscous_modulus():
    v = vessel(wall_viscosity_pa_s=1.0e3)  # h Cv / R = 1e3 Pa s (Table 4.1 convention)
    cv = 1.0e3 * 0.011 / 0.0009
    assert v.cv_pa_s == pytest.approx(cv)
    assert v.shell.D0 == pytest.approx(0.0009 / 0.011**2 * cv * (1 + 0.0009**2 / (12 * 0.011**2)))
    assert v.shell.D2 == pytest.approx(0.0009**3 / 12 * cv)
    assert v.shell.D1 == pytest.approx(2 * 0.0009**3 / (12 * 0.011**2) * 0.5 * cv)  # D_v = sigma C_v


def test_pressure_law_5_2_and_thin_wall_laplace_limit():
    v = vessel(wall_viscosity_pa_s=500.0)
    eta, deta = 1e-4, 3e-3
    expected = (
        1.0587e6 * 0.0009 / (0.75 * 0.011) * (1 + 0.0009**2 / (12 * 0.011**2)) * eta / 0.011
        + 500.0 / 0.011 * (1 + 0.0009**2 / (12 * 0.011**2)) * deta
    )
    assert v.pressure_pa(eta, deta) == pytest.approx(expected, rel=1e-13)
    # thin-wall Laplace law p = E h eta / (R^2 (1 - s^2)) within the bending term h^2/12R^2
    laplace = 1.0587e6 * 0.0009 / (0.011**2 * 0.75)
    assert v.stiffness_pa_m / laplace - 1 == pytest.approx(0.0009**2 / (12 * 0.011**2), rel=1e-12)


def test_scales_for_table_4_1_latex_tube():
    v, f = vessel(), fluid()
    c = par.wave_speed_m_s(v, f)
    assert c == pytest.approx(math.sqrt(0.011 * v.stiffness_pa_m / 2000.0))
    assert 7.5 < c < 7.7  # m/s
    assert par.omega_energy_1_s(v, f) == pytest.approx(c / 0.34)
    # the two definitions (3.21) and (4.3) differ by sqrt(2) up to the bending term
    ratio = par.omega_scaling_1_s(v, f) / par.omega_energy_1_s(v, f)
    assert ratio == pytest.approx(math.sqrt(2) / math.sqrt(v.bending_factor), rel=1e-12)
    assert v.aspect_ratio == pytest.approx(0.011 / 0.34)
    assert par.womersley_number(v, f, 1.0) == pytest.approx(0.011 * math.sqrt(2 * math.pi * 1000 / 3.5e-3))
    # Re0 ~ 1000 and Sh0 ~ 1 for a physiological pressure scale, as §4 states
    assert 500 < par.reynolds_0(v, f, 1e4) < 2000
    assert 0.3 < par.strouhal_0(v, f, 1e4) < 3
    V = par.velocity_scale_m_s(v, f, 1e4)
    assert par.strouhal_0(v, f, 1e4) == pytest.approx(0.011 * par.omega_scaling_1_s(v, f) / V)
    assert par.displacement_ratio(v, 1e4) == pytest.approx(1e4 / (2 * v.membrane_stiffness_pa))


@pytest.mark.parametrize(
    "key,value",
    [
        ("radius_m", 0.0),
        ("length_m", -1.0),
        ("wall_thickness_m", 0.0),
        ("young_modulus_pa", -5.0),
        ("poisson_ratio", 0.6),
        ("poisson_ratio", -1.0),
        ("wall_density_kg_m3", 0.0),
        ("wall_viscosity_pa_s", -1.0),
        ("radius_m", float("nan")),
    ],
)
def test_unphysical_vessel_parameters_are_refused(key, value):
    with pytest.raises(ParameterError) as exc:
        Vessel(**{**dict(radius_m=0.011, length_m=0.34, wall_thickness_m=0.0009, young_modulus_pa=1e6), key: value})
    assert exc.value.name == key
    assert key in str(exc.value)


def test_negative_fluid_viscosity_is_refused():
    with pytest.raises(ParameterError, match="viscosity_pa_s"):
        fluid(viscosity_pa_s=-1e-3)
    with pytest.raises(ParameterError, match="density_kg_m3"):
        fluid(density_kg_m3=0.0)


def test_parameters_are_immutable():
    v = vessel()
    with pytest.raises(AttributeError):
        v.radius_m = 1.0  # type: ignore[misc]


def test_the_shell_at_another_radius_and_thickness_is_2_15_there():
    """A taper's cross-sections (Segment.at): (2.5)'s C0 and the viscous D0 at the radius and
    thickness given, the vessel's modulus, Poisson ratio, wall viscosity and prestress."""
    v = vessel(reference_pressure_pa=1000.0, poisson_ratio=0.45, wall_viscosity_pa_s=2.0e3)
    E, s, pr = v.young_modulus_pa, 0.45, 1000.0
    for R, h in ((0.004, 0.0004), (0.0131, 0.0011)):
        sh = v.shell_at(R, h)
        c0_from_2_5 = (h * E / (R * (1 - s**2)) + pr) / R + h**3 * E / (12 * (1 - s**2)) / R**4
        assert sh.C0 == pytest.approx(c0_from_2_5, rel=1e-14)
        cv = 2.0e3 * R / h
        assert sh.D0 == pytest.approx(h / R**2 * cv * (1 + h**2 / (12 * R**2)), rel=1e-14)
        assert sh.D1 == pytest.approx(2 * h**3 / (12 * R**2) * s * cv, rel=1e-14)
    assert v.shell_at(v.radius_m, v.wall_thickness_m) == v.shell
