"""The file formats a user writes are documented where the loader is, and agree with it: every
key the loader accepts is in the module's docstring, and every key the docstring shows is
accepted; every extractor says what it returns."""

import hashlib
import re
import shutil
from pathlib import Path

import pytest

from pipeline import cli, datasets, experiments
from pipeline.experiments import EXPERIMENTS_DIR
from pipeline.extract import EXTRACTORS


def _documented(doc: str, table: str) -> set[str]:
    """The keys of one TOML table of a docstring example (``[[metrics]]``, ``[experiment]``):
    the lines ``key = ...`` after its header, up to the next header."""
    block = doc.split(table, 1)[1]
    block = re.split(r"\n\s*\[", block, maxsplit=1)[0]
    return set(re.findall(r"^\s{4}([a-z_0-9]+) = ", block, flags=re.M))


@pytest.mark.parametrize(
    "table,keys",
    [
        ("[experiment]\n", experiments._EXP_KEYS),
        ("[inputs]", experiments._INPUT_KEYS),
        ("[[simulations]]", experiments._SIM_KEYS - {"set", "sweep"}),
        ("[[metrics]]", experiments._METRIC_KEYS),
    ],
)
def test_experiment_docstring_agrees_with_the_loader(table, keys):
    shown = _documented(experiments.__doc__, table)
    assert shown <= keys, f"documented but refused: {sorted(shown - keys)}"
    assert keys <= shown, f"accepted but not documented: {sorted(keys - shown)}"


def test_dataset_docstring_agrees_with_the_loader():
    doc = datasets.__doc__
    shown = _documented(doc, "[files.columns.<name>]")
    assert shown == datasets._COLUMN_KEYS, shown ^ datasets._COLUMN_KEYS
    assert {"name", "citation", "doi", "description"} <= _documented(doc, "[dataset]") <= datasets._DATASET_KEYS
    assert {"path", "sha256", "description"} <= _documented(doc, "[[files]]") <= datasets._FILE_KEYS


def test_every_extractor_is_listed_with_its_arguments_and_what_it_returns(capsys):
    assert cli.main(["list", "--extractors"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(EXTRACTORS)
    for name, line in zip(sorted(EXTRACTORS), lines, strict=True):
        assert line.startswith(f"{name}(") and "): " in line, line  # every one has its docstring
    assert any(line.startswith("series_error(sim, column, dataset, file, series_column, metric=") for line in lines)


DOCS = Path(__file__).resolve().parent.parent / "docs" / "inputs.md"
README = Path(__file__).resolve().parent.parent / "README.md"


def _examples() -> dict[str, str]:
    text = DOCS.read_text(encoding="utf-8")
    return dict(re.findall(r"<!-- example: (\w+) -->\n```toml\n(.*?)```", text, flags=re.S))


def test_the_documented_examples_load(tmp_path):
    """The dataset, experiment and sweep examples of docs/inputs.md load as written (the
    dataset with a CSV of its columns and its checksum filled in)."""
    from pipeline.datasets import load_dataset
    from pipeline.sweep import load_sweep

    ex = _examples()
    assert set(ex) == {"dataset", "experiment", "sweep"}
    ds = tmp_path / "datasets" / "my-bench"
    ds.mkdir(parents=True)
    rows = ["time_s,p_mid_mmhg,d_mid_mm"] + [f"{i / 100},{80 + i % 40},{20 + 0.01 * (i % 40)}" for i in range(100)]
    (ds / "bench.csv").write_text("\n".join(rows) + "\n")
    sha = hashlib.sha256((ds / "bench.csv").read_bytes()).hexdigest()
    (ds / "manifest.toml").write_text(ex["dataset"])  # as the docs show it: the checksum left empty
    # the documented next step writes it
    assert cli.main(["dataset-checksums", "my-bench", "--root", str(tmp_path / "datasets")]) == 0
    assert sha in (ds / "manifest.toml").read_text()
    d = load_dataset("my-bench", tmp_path / "datasets")
    assert d.series_datums["bench.csv"] == {"pressure_mid_pa": "gauge"}
    assert d.series["bench.csv"]["diameter_mid_m"].iloc[0] == pytest.approx(0.02)
    (tmp_path / "experiments" / "simulations").mkdir(parents=True)
    shutil.copy(
        EXPERIMENTS_DIR / "simulations" / "femoral-fig-8-2.toml", tmp_path / "experiments" / "simulations" / "tube.toml"
    )
    (tmp_path / "experiments" / "mine.toml").write_text(ex["experiment"])
    exp = experiments.load_experiment(tmp_path / "experiments" / "mine.toml", EXTRACTORS, {"my-bench"})
    assert [m.id for m in exp.metrics] == ["pressure_shape", "peak_pressure"]
    (tmp_path / "sweeps").mkdir()
    shipped = (EXPERIMENTS_DIR / "texas-heart-latex-tube.toml").as_posix()
    (tmp_path / "sweeps" / "s.toml").write_text(
        ex["sweep"].replace("../experiments/texas-heart-latex-tube.toml", shipped)
    )
    assert len(load_sweep(tmp_path / "sweeps" / "s.toml").points) == 2


def test_the_readme_configuration_loads_and_names_every_key(tmp_path):
    """The README's configuration example (the complete list of keys) loads, and every key
    the loader accepts for the vessel, fluid, model and numerics is in it."""
    from pipeline import config

    text = README.read_text(encoding="utf-8")
    block = re.search(r"## A simulation.*?```toml\n(.*?)```", text, flags=re.S).group(1)
    (tmp_path / "outlet.csv").write_text("time_s,pressure_pa\n0,0\n0.5,100\n1,0\n")
    (tmp_path / "sim.toml").write_text(block)
    cfg = config.load_config(tmp_path / "sim.toml")
    assert cfg.numerics.duration_s == 10.0
    keys = set(re.findall(r"^#?\s*([a-z_0-9]+) = ", block, flags=re.M))
    for group in (config._VESSEL_KEYS, config._FLUID_KEYS, set(config._NUMERICS_KEYS), config._MODEL_KEYS):
        assert group <= keys, sorted(group - keys)
