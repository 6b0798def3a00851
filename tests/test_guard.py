"""The regime guard measures: the size of each correction against the zeroth order, U/c, the
mass balance and the flow-end residual, with a warning line when one is outside its bound."""

import numpy as np
from helpers import fluid, sine, vessel

from pipeline.model import (
    FlowEnd,
    Fluid,
    FourierPressure,
    ModelOptions,
    Numerics,
    Problem,
    Simulation,
    Vessel,
    WindkesselEnd,
    validity,
)


def _aorta_sized():
    """A synthetic aorta-sized vessel (R 12 mm, elastic wall, the carotid benchmark's wall and
    fluid) driven by a pulsatile inflow of mean 1.03e-4 m^3/s into a three-element Windkessel
    (the carotid's scaled by the area ratio 16)."""
    v = Vessel(
        radius_m=0.012,
        length_m=0.504,
        wall_thickness_m=1.2e-3,
        young_modulus_pa=7e5,
        poisson_ratio=0.5,
        reference_pressure_pa=10933.3,
        prestress_term=False,
    )
    f = Fluid(density_kg_m3=1060.0, viscosity_pa_s=4e-3)
    q = FourierPressure(1.0 / 1.1, 1.03e-4, (0.6e-4, -0.5e-4, 0.1e-4), (1.3e-4, 0.4e-4, -0.3e-4))
    wk = WindkesselEnd(2.4875e8 / 16, 1.7529e-10 * 16, 1.8697e9 / 16, venous_pressure_pa=-10933.3)
    return Problem(v, f, FlowEnd(q, "inlet"), wk)


def _run(pr, corr, dt=1.1 / 300, nz=16, nr=14):
    num = Numerics(2.2, nz, nr, dt, 2 * dt, 2.2, 0.0, start="periodic")
    return Simulation(pr, num, ModelOptions(corr, pressure_law="linear")).run()


def test_the_guard_warns_on_an_aorta_sized_flow_driven_case_with_the_paper_correction():
    res = _run(_aorta_sized(), ("delta", "epsilon-paper"))
    reg = res.regime
    assert reg["corrections"]["epsilon"]["flow_mean"] > 0.5  # (5.6)'s own mean flow: ~1.2 of the amplitude
    joined = "\n".join(res.warnings)
    assert "epsilon-correction is" in joined and "mass balance" in joined and "flow end" in joined, res.warnings
    assert 0 < reg["speed_ratio"] < validity.LARGEST_SPEED_RATIO


def test_consistent_corrections_keep_the_residuals_at_round_off_on_the_same_case():
    res = _run(_aorta_sized(), ("delta", "epsilon"))
    reg = res.regime
    assert abs(reg["mass_balance"]) < 1e-12 and reg["flow_end_residual"] < 1e-12
    assert reg["corrections"]["epsilon"]["flow_mean"] < 1e-3  # the flow end pins its mean (to the sampling)
    assert not any("mass balance" in w or "flow end" in w for w in res.warnings)


def test_no_warning_where_every_correction_is_below_three_epsilon():
    pr = Problem(vessel(), fluid(), sine(300.0), sine(150.0))
    res = Simulation(pr, Numerics(2.0, 16, 13, 1e-2, 1e-2, 2.0, 0.0, start="periodic"), ModelOptions()).run()
    eps = res.regime["epsilon"]
    sizes = res.regime["corrections"]
    assert all(s["largest"] < 3 * eps for s in sizes.values()), sizes
    assert res.warnings == []


def test_a_supercritical_speed_is_warned():
    reg = {"epsilon": 0.03, "speed_ratio": 0.7}
    assert any("U/c" in w for w in validity.warnings_for(reg, "expansion", ()))
    reg["speed_ratio"] = 0.2
    assert validity.warnings_for(reg, "expansion", ()) == []


def test_correction_sizes_measure_mean_and_oscillating_parts():
    t = np.linspace(0, 1, 101)[:-1]
    probes = {
        "flow00_mid_m3_s": 1.0 + np.sin(2 * np.pi * t),
        "flow01_mid_m3_s": 0.05 + 0.02 * np.sin(2 * np.pi * t),
        "flow10_mid_m3_s": np.zeros_like(t),
        "eta00_mid_m": 2.0 * np.ones_like(t),
        "eta01_mid_m": 0.1 * np.ones_like(t),
        "eta10_mid_m": np.zeros_like(t),
    }
    s = validity.correction_sizes(probes, slice(None), ("delta",), None)
    assert set(s) == {"delta"}
    assert abs(s["delta"]["flow_mean"] - 0.05) < 1e-12
    assert abs(s["delta"]["flow_oscillating"] - 0.02) < 1e-3
    assert abs(s["delta"]["eta"] - 0.05) < 1e-12
    assert s["delta"]["largest"] == max(s["delta"]["flow_mean"], s["delta"]["flow_oscillating"], s["delta"]["eta"])


def test_the_regime_label_says_inside_the_measured_regime_only_where_it_was_measured():
    # ADAN56's aortic arch (measured): delta 0.19, epsilon = R/L 0.21, nothing outside the guard's limits
    arch = {"delta": 0.19, "epsilon": 0.21, "outside": []}
    label = validity.regime_label(arch, "expansion")
    assert "inside the measured regime" not in label and "0.21" in label and "no measured regime" in label
    assert validity.regime_label({"delta": 0.05, "epsilon": 0.024, "outside": []}, "expansion").startswith(
        "inside the measured regime"
    )
    assert validity.regime_label({"epsilon": 0.03, "outside": ["a", "b"]}, "expansion") == "a; b"
    assert "free-boundary" in validity.regime_label({"epsilon": 0.03, "outside": []}, "free-boundary")


def test_the_free_boundary_is_guarded_for_its_residuals_speed_and_epsilon_correction():
    reg = {"epsilon": 0.03, "delta": 0.5, "mass_balance": 1e-3, "flow_end_residual": 0.1, "speed_ratio": 0.7}
    reg["corrections"] = {"epsilon": {"flow_mean": 0.2, "largest": 0.2}}
    lines = validity.warnings_for(reg, "free-boundary", ("epsilon-paper",))
    assert any("mass balance" in w for w in lines) and any("flow end" in w for w in lines)
    assert any("U/c" in w for w in lines) and any("epsilon-correction" in w for w in lines)
    assert not any("delta =" in w for w in lines)  # not expanded in delta
