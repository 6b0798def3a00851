"""End conditions, start and periodic tolerance in configuration files: read, written back
(the resolved configuration repeats the run), and refused with one line when wrong."""

import json
from pathlib import Path

import pytest

from pipeline import cli
from pipeline.tables import read_table

FLOW_WK = """
[vessel]
radius_m = 0.003
length_m = 0.126
wall_thickness_m = 0.0003
young_modulus_pa = 7.0e5
reference_pressure_pa = 10933.3
[fluid]
density_kg_m3 = 1060.0
viscosity_pa_s = 4.0e-3
[inlet]
condition = "flow"
kind = "table"
file = "inflow.csv"
periodic = true
[outlet]
condition = "windkessel"
proximal_resistance_pa_s_m3 = 2.4875e8
compliance_m3_pa = 1.7529e-10
distal_resistance_pa_s_m3 = 1.8697e9
venous_pressure_pa = -10933.3
initial_pressure_pa = 0.0
[model]
corrections = []
prestress_term = false
[numerics]
duration_s = 1.1
axial_elements = 16
radial_nodes = 17
time_step_s = 1.1e-3
output_interval_s = 1.1e-2
start = "periodic"
"""
# synthetic, smooth inflow over one 1.1 s period (not the benchmark's table)
INFLOW = "time_s,flow_m3_s\n" + "\n".join(
    f"{t:.6f},{6e-6 + 3e-6 * __import__('math').sin(2 * 3.141592653589793 * t / 1.1) ** 2:.9e}"
    for t in [i * 1.1 / 20 for i in range(21)]
)


def _write(tmp_path: Path, text: str = FLOW_WK, table: str = INFLOW) -> Path:
    (tmp_path / "inflow.csv").write_text(table)
    cfg = tmp_path / "sim.toml"
    cfg.write_text(text)
    return cfg


def test_flow_inlet_windkessel_outlet_runs_writes_its_state_and_repeats(tmp_path):
    cfg = _write(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["simulate", str(cfg), "--out", str(a), "--quiet"]) == 0
    header = list(read_table(a / "probes.parquet"))
    assert header[-1] == "windkessel_pressure_pa"
    resolved = (a / "config.resolved.toml").read_text()
    assert 'condition = "windkessel"' in resolved and 'start = "periodic"' in resolved
    assert "prestress_term = false" in resolved
    assert cli.main(["simulate", str(a / "config.resolved.toml"), "--out", str(b), "--quiet"]) == 0
    assert (a / "probes.parquet").read_bytes() == (b / "probes.parquet").read_bytes()
    summary = json.loads((a / "summary.json").read_text())
    assert summary["periodicity"]["cycles"] == pytest.approx(1.0)


def test_resistance_and_fourier_flow(tmp_path):
    text = FLOW_WK.replace(
        'kind = "table"\nfile = "inflow.csv"\nperiodic = true',
        'kind = "fourier"\nfrequency_hz = 1.0\nmean_m3_s = 5e-6\ncos_m3_s = [1e-6]\nsin_m3_s = [0.0]',
    )
    text = (
        text.replace(
            text[text.index('condition = "windkessel"') : text.index("[model]")],
            'condition = "resistance"\nresistance_pa_s_m3 = 2.1e9\n\n',
        )
        .replace("duration_s = 1.1", "duration_s = 1.0")
        .replace("time_step_s = 1.1e-3", "time_step_s = 1e-3")
    )
    text = text.replace("output_interval_s = 1.1e-2", "output_interval_s = 1e-2")
    cfg = _write(tmp_path, text)
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert "windkessel_pressure_pa" not in read_table(tmp_path / "o" / "probes.parquet")


BAD = [
    ("proximal_resistance_pa_s_m3 = 2.4875e8", "proximal_resistance_pa_s_m3 = -1.0", "[outlet] proximal_resistance"),
    ("compliance_m3_pa = 1.7529e-10", "compliance_m3_pa = 0.0", "[outlet] compliance_m3_pa = 0.0"),
    ("compliance_m3_pa = 1.7529e-10\n", "", "[outlet] compliance_m3_pa missing"),
    ('condition = "windkessel"', 'condition = "windkesel"', "[outlet] condition = 'windkesel'"),
    ('condition = "flow"', 'condition = "windkessel"', "[inlet] condition = 'windkessel'"),
    ("initial_pressure_pa = 0.0", "initial_pressure_pa = 0.0\nresistance_pa_s_m3 = 1.0", "resistance_pa_s_m3"),
    ('start = "periodic"', 'start = "steady"', "[numerics] start = 'steady'"),
    ("prestress_term = false", "prestress_term = 0", "[model] prestress_term = 0"),
    (
        'condition = "windkessel"\nproximal_resistance_pa_s_m3 = 2.4875e8\ncompliance_m3_pa = 1.7529e-10\n'
        "distal_resistance_pa_s_m3 = 1.8697e9\nvenous_pressure_pa = -10933.3\ninitial_pressure_pa = 0.0",
        'condition = "flow"\nkind = "fourier"\nfrequency_hz = 1.0\nmean_m3_s = 1e-6',
        "flow at both ends",
    ),
]


@pytest.mark.parametrize("old,new,message", BAD)
def test_bad_end_conditions_give_one_line_and_exit_2(tmp_path, capsys, old, new, message):
    text = FLOW_WK.replace(old, new, 1)
    assert text != FLOW_WK
    cfg = _write(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert message in err, err
    assert str(cfg) in err
    assert not out.exists()


def test_a_flow_table_without_its_column_is_refused(tmp_path, capsys):
    cfg = _write(tmp_path, table=INFLOW.replace("flow_m3_s", "pressure_pa"))
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "inflow.csv" in err and "column flow_m3_s missing" in err, err


def test_a_table_in_ml_s_or_mmhg_is_converted_on_reading(tmp_path):
    """A boundary table may carry any unit of its dimension in its column names (the one
    table of pipeline.units); the values inside are SI."""
    from pipeline.config import load_config, read_table
    from pipeline.units import MMHG_PA

    si = read_table(_write(tmp_path).parent / "inflow.csv", "t", "flow_m3_s")
    lines = INFLOW.splitlines()
    rows = (r.split(",") for r in lines[1:])
    ml = ["time_ms,flow_ml_s"] + [f"{float(a) * 1e3!r},{float(b) * 1e6!r}" for a, b in rows]
    (tmp_path / "inflow_ml.csv").write_text("\n".join(ml) + "\n")
    t, q = read_table(tmp_path / "inflow_ml.csv", "t", "flow_m3_s")
    assert t == pytest.approx(si[0], rel=1e-15) and q == pytest.approx(si[1], rel=1e-15)
    # the configuration loads with it and drives the same flow
    a = load_config(_write(tmp_path, table=INFLOW))
    b = load_config(_write(tmp_path, FLOW_WK.replace('"inflow.csv"', '"inflow_ml.csv"'), INFLOW))
    tt = [0.1, 0.37, 0.9]
    assert b.problem.inlet.waveform(tt) == pytest.approx(a.problem.inlet.waveform(tt), rel=1e-12)
    # a pressure table in mmHg
    (tmp_path / "p.csv").write_text("time_s,pressure_mmhg\n0,80\n0.5,120\n1,80\n")
    assert read_table(tmp_path / "p.csv", "t")[1] == pytest.approx([80 * MMHG_PA, 120 * MMHG_PA, 80 * MMHG_PA])


def test_a_table_in_the_wrong_dimension_is_one_line(tmp_path, capsys):
    """A pressure in mm (or in no unit) is refused with the column and the units it may take."""
    cfg = _write(tmp_path, table=INFLOW.replace("flow_m3_s", "flow_mm"))
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "column flow_m3_s = 'flow_mm'" in err, err
    assert "ml/s" in err and "m^3/s" in err, err
