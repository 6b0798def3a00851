"""Datasets: manifests, checksums, units at the edge, kinds, and clear errors."""

import shutil
from pathlib import Path

import pytest

from pipeline.datasets import DATASETS_DIR, KINDS, load_dataset
from pipeline.errors import ConfigError
from pipeline.units import MMHG_PA, to_si

SHIPPED = ["texas-heart-mock-loop", "armentano-canine-aorta", "armentano-human-femoral"]
TESTDATA = Path(__file__).parent / "data"


def test_unit_conversions():
    assert to_si(84, "mmHg") == (pytest.approx(84 * 133.322387415), "Pa")
    assert to_si(3.8e4, "dyn*s/cm^2") == (pytest.approx(3.8e3), "Pa*s")
    assert to_si(2.22, "cm") == (pytest.approx(0.0222), "m")
    assert to_si(6.25, "mm") == (pytest.approx(0.00625), "m")
    assert to_si(10, "dyn/cm^2") == (pytest.approx(1.0), "Pa")
    with pytest.raises(KeyError):
        to_si(1.0, "furlong")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_datasets_load_with_provenance(name):
    d = load_dataset(name)
    assert d.citation and d.description
    assert set(d.facts["kind"]) <= set(KINDS)
    assert (d.facts["source"].str.len() > 0).all()
    assert len(d.checksums) == 1


def test_values_are_si_and_match_the_paper():
    t = load_dataset("texas-heart-mock-loop")
    assert t.fact("diameter_at_reference_pressure") == pytest.approx(0.0222)
    assert t.fact("peak_systolic_pressure") == pytest.approx(148 * MMHG_PA)
    assert t.fact("maximal_displacement_mid") == pytest.approx(0.0008)
    c = load_dataset("armentano-canine-aorta")
    assert c.fact("viscous_modulus_lower") == pytest.approx(3.8e3)
    assert c.fact("viscous_modulus_upper") == pytest.approx(7.8e3)
    # C_v = (h Cv/R) R / h reproduces the paper's interval to its printed precision
    R, h = c.fact("radius"), c.fact("wall_thickness")
    assert c.fact("viscous_modulus_lower") * R / h == pytest.approx(c.fact("cv_lower"), rel=2e-3)
    assert c.fact("viscous_modulus_upper") * R / h == pytest.approx(c.fact("cv_upper"), rel=2e-3)
    f = load_dataset("armentano-human-femoral")
    note = f.facts.set_index("quantity").loc["ddt_diameter_coefficient", "note"]
    assert "UNCERTAIN" in note


def test_user_series_dataset_in_the_drop_in_format():
    d = load_dataset("synthetic-bench", root=TESTDATA)
    s = d.series["series.csv"]
    assert list(s.columns) == ["time_s", "pressure_inlet_pa", "diameter_mid_m"]
    assert s["pressure_inlet_pa"].iloc[1] == pytest.approx(110 * MMHG_PA)
    assert s["diameter_mid_m"].iloc[1] == pytest.approx(0.0202)
    # units and datums kept beside the SI values
    assert d.series_units["series.csv"] == {"time_s": "s", "pressure_inlet_pa": "Pa", "diameter_mid_m": "m"}
    assert d.series_datums["series.csv"] == {"pressure_inlet_pa": "gauge"}


def test_datum_belongs_to_pressures_only(tmp_path):
    """A datum on a column that is no pressure, or a misspelt key, is one line."""
    shutil.copytree(TESTDATA / "synthetic-bench", tmp_path / "s")
    m = tmp_path / "s" / "manifest.toml"
    _edit(m, 'canonical = "diameter_mid_m"\n', 'canonical = "diameter_mid_m"\ndatum = "gauge"\n')
    with pytest.raises(ConfigError, match=r"d_mm.datum = 'gauge'.*no datum for a column in mm"):
        load_dataset("s", root=tmp_path)
    _edit(m, 'canonical = "diameter_mid_m"\ndatum = "gauge"\n', 'canonical = "diameter_mid_m"\ndatun = "gauge"\n')
    with pytest.raises(ConfigError, match=r"d_mm datun.*one of the keys"):
        load_dataset("s", root=tmp_path)


@pytest.fixture
def copy(tmp_path):
    shutil.copytree(DATASETS_DIR / "texas-heart-mock-loop", tmp_path / "texas")
    return tmp_path


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_checksum_mismatch(copy):
    _edit(copy / "texas" / "reported.csv", "2.22,cm", "2.23,cm")
    with pytest.raises(ConfigError, match="sha256"):
        load_dataset("texas", root=copy)


def test_manifest_missing_a_unit(copy):
    _edit(
        copy / "texas" / "manifest.toml",
        'quantity = "the number as printed"\nunit = "row"\n',
        'quantity = "the number as printed"\n',
    )
    with pytest.raises(ConfigError, match=r"columns.value.unit missing"):
        load_dataset("texas", root=copy)


def test_manifest_unknown_kind(copy):
    _edit(copy / "texas" / "manifest.toml", 'unit = "row"\nkind = "row"', 'unit = "row"\nkind = "guessed"')
    with pytest.raises(ConfigError, match="guessed"):
        load_dataset("texas", root=copy)


def test_unknown_unit_in_a_row(copy):
    csv = copy / "texas" / "reported.csv"
    _edit(csv, "2.22,cm", "2.22,inch")
    import hashlib

    digest = hashlib.sha256(csv.read_bytes()).hexdigest()
    man = copy / "texas" / "manifest.toml"
    text = man.read_text()
    import re

    man.write_text(re.sub(r'sha256 = "[0-9a-f]+"', f'sha256 = "{digest}"', text))
    with pytest.raises(ConfigError, match=r"unit \(line 2\) = 'inch'"):
        load_dataset("texas", root=copy)


def test_dataset_path_outside_the_datasets_folder(copy):
    with pytest.raises(ConfigError, match="a path inside"):
        load_dataset("../elsewhere", root=copy)
    _edit(copy / "texas" / "manifest.toml", 'path = "reported.csv"', 'path = "../../etc/passwd"')
    with pytest.raises(ConfigError, match="a path inside"):
        load_dataset("texas", root=copy)


def test_reconstructed_column_needs_a_recipe(tmp_path):
    shutil.copytree(TESTDATA / "synthetic-bench", tmp_path / "s")
    _edit(tmp_path / "s" / "manifest.toml", 'recipe = "synthetic sine, see the file header"\n', "")
    with pytest.raises(ConfigError, match="recipe"):
        load_dataset("s", root=tmp_path)


def test_a_column_takes_its_unit_from_its_name_and_the_dimensions_must_agree(tmp_path):
    """``unit`` may be left out when the column's name carries it (p_in_mmhg); a unit whose
    dimension differs from the name's or the canonical name's is one line."""
    shutil.copytree(TESTDATA / "synthetic-bench", tmp_path / "s")
    m = tmp_path / "s" / "manifest.toml"
    _edit(m, 'quantity = "inlet pressure"\nunit = "mmHg"\n', 'quantity = "inlet pressure"\n')
    d = load_dataset("s", root=tmp_path)
    assert d.series["series.csv"]["pressure_inlet_pa"].iloc[1] == pytest.approx(110 * MMHG_PA)
    _edit(m, 'quantity = "inlet pressure"\n', 'quantity = "inlet pressure"\nunit = "mm"\n')
    with pytest.raises(ConfigError, match=r"p_in_mmhg.unit = 'mm'.*dimension its name p_in_mmhg carries"):
        load_dataset("s", root=tmp_path)
    # a column without a unit in its name, given the wrong dimension for its canonical name
    shutil.copytree(TESTDATA / "synthetic-bench", tmp_path / "t")
    m = tmp_path / "t" / "manifest.toml"
    _edit(m, 'unit = "mm"\n', 'unit = "mmHg"\n')
    with pytest.raises(ConfigError, match=r"d_mm.unit = 'mmHg'"):
        load_dataset("t", root=tmp_path)


def test_units_table_reads_names():
    from pipeline.model.observe import PROBE_COLUMNS
    from pipeline.units import split_column, unit_of_column

    assert split_column("pressure_mmhg") == ("pressure", "mmHg")
    assert split_column("flow_mid_ml_s") == ("flow_mid", "ml/s")
    assert split_column("flow_mid_m3_s") == ("flow_mid", "m^3/s")
    assert split_column("vz_axis_mid_m_s") == ("vz_axis_mid", "m/s")
    assert split_column("time_ms") == ("time", "ms")
    assert split_column("quantity") == ("quantity", None)
    expected = {"time_s": "s", "eta_mid_m": "m", "pressure_mid_pa": "Pa", "flow_mid_m3_s": "m^3/s"}
    expected["vz_axis_mid_m_s"] = "m/s"
    for col in PROBE_COLUMNS:
        assert unit_of_column(col) == expected.get(col, unit_of_column(col)) != "-", col
    assert unit_of_column("pressure_mmhg") == "-"  # not an SI column: the run files never write one
