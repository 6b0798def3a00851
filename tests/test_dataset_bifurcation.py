"""The aortic-bifurcation benchmark's dataset (Boileau et al. 2015, benchmark 4): it loads with
its checksums, SI units and kinds, its numbers are those of the files it was copied from, and
the benchmark's 1D scheme against the 3D solution reproduces the figures the shared README
quotes (which would catch a swapped column, a wrong unit or a site's files mixed up)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.datasets import load_dataset
from pipeline.extract import Context, aligned_error

NAME = "boileau-2015-aortic-bifurcation"
SITES = {"aorta_mid": "mid", "junction": "outlet", "iliac_mid": "mid"}
SHARED = Path("/work/shared/benchmarks/boileau-2015-aortic-bifurcation")
#: shared/benchmarks/README.md, the FV scheme against the 3D reference (RMS, max), per site
README_FV = {
    "aorta_mid": {"pressure": (0.0040, 0.0068), "flow": (0.0081, 0.0244), "radius_change": (0.0133, 0.0267)},
    "junction": {"pressure": (0.0044, 0.0080), "flow": (0.0108, 0.0328), "radius_change": (0.0243, 0.0505)},
    "iliac_mid": {"pressure": (0.0053, 0.0104), "flow": (0.0054, 0.0194), "radius_change": (0.0229, 0.0526)},
}


@pytest.fixture(scope="module")
def data():
    return load_dataset(NAME)


def test_loads_with_checksums_units_and_kinds(data):
    assert "Boileau" in data.citation and data.doi == "10.1002/cnm.2732"
    files = {"parameters.csv", "inflow.csv"} | {f"{p}_{s}.csv" for p in ("reference_3d", "scheme_1d_fv") for s in SITES}
    assert set(data.checksums) == files
    assert set(data.facts["kind"]) == {"reported"}
    # SI on loading: mm -> m, kPa -> Pa, mPa*s -> Pa*s
    assert data.fact("aorta_radius_at_diastole") == pytest.approx(8.6e-3)
    assert data.fact("iliac_wall_thickness") == pytest.approx(0.72e-3)
    assert data.fact("aorta_young_modulus") == pytest.approx(5.0e5)
    assert data.fact("blood_viscosity") == pytest.approx(4.0e-3)
    assert data.fact("diastolic_pressure") == pytest.approx(9466.7)
    assert data.fact("iliac_distal_resistance") == pytest.approx(3.1013e9)
    assert data.series_kinds["inflow.csv"] == {"time_s": "reported", "flow_m3_s": "reported"}
    for site, probe in SITES.items():
        for prefix, model in (("reference_3d", "3D fluid-structure"), ("scheme_1d_fv", "finite-volume")):
            rel = f"{prefix}_{site}.csv"
            cols = [f"pressure_{probe}_abs_pa", f"flow_{probe}_m3_s", f"radius_change_{probe}_m"]
            assert list(data.series[rel].columns) == ["time_s", *cols]
            assert set(data.series_kinds[rel].values()) == {"simulated"}
            assert all(model in m for m in data.series_models[rel].values())
            assert len(data.series[rel]) == 1100


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared benchmark folder is not on this machine")
@pytest.mark.parametrize(
    "rel,raw",
    [
        ("reference_3d_aorta_mid.csv", "B3D_AortaMid.txt"),
        ("reference_3d_junction.csv", "B3D_Junction.txt"),
        ("reference_3d_iliac_mid.csv", "B3D_IliacMid.txt"),
        ("scheme_1d_fv_aorta_mid.csv", "FV_aorta-bif.dat"),
        ("scheme_1d_fv_junction.csv", "FV_aorta_bif-bif.dat"),
        ("scheme_1d_fv_iliac_mid.csv", "FV_iliac-bif.dat"),
        ("inflow.csv", "ibif_inlet.dat"),
    ],
)
def test_numbers_are_the_source_files(data, rel, raw):
    source = np.loadtxt(SHARED / raw)
    scale = [1.0, 1e3, 1e-6, 1e-3] if source.shape[1] == 4 else [1.0, 1.0]  # kPa, ml/s, mm -> SI
    np.testing.assert_array_equal(data.series[rel].to_numpy(), source * np.array(scale))


@pytest.mark.parametrize("site", SITES)
@pytest.mark.parametrize("quantity", ["pressure", "flow", "radius_change"])
def test_fv_scheme_against_3d_reproduces_the_quoted_figures(data, site, quantity):
    """The comparison practice of the carotid experiment (last cycle aligned on the site's flow)
    on the two dataset series gives the README's figures to their last printed digit. The
    junction's columns (the aorta's outlet) are renamed to the practice's mid names here."""
    probe = SITES[site]
    rename = {f"{q}_{probe}_{u}": f"{q}_mid_{u}" for q, u in (("pressure", "abs_pa"), ("flow", "m3_s"))}
    rename[f"radius_change_{probe}_m"] = "radius_change_mid_m"
    series = {f: s.rename(columns=rename) for f, s in data.series.items()}
    datums = {f: {rename.get(c, c): d for c, d in cols.items()} for f, cols in data.series_datums.items()}
    ctx = Context({}, datasets={NAME: type(data)(**{**data.__dict__, "series": series, "series_datums": datums})})
    for stat, quoted in zip(("rms", "max"), README_FV[site][quantity], strict=True):
        value, _ = aligned_error(
            ctx, NAME, f"reference_3d_{site}.csv", quantity, stat, candidate_file=f"scheme_1d_fv_{site}.csv"
        )
        assert value == pytest.approx(quoted, abs=5e-5), (site, quantity, stat)


def test_inflow_is_one_cycle_with_both_end_points(data):
    q = data.series["inflow.csv"]
    assert q["time_s"].iloc[0] == 0.0 and q["time_s"].iloc[-1] == pytest.approx(data.fact("period"))
    assert isinstance(q, pd.DataFrame) and len(q) == 100
