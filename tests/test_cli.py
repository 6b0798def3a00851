"""The command line contract: files written, runs repeatable, bad input refused cleanly."""

import csv
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline import cli
from pipeline.atomic import atomic_directory
from pipeline.progress import Progress
from pipeline.runs import open_fields, write_result
from pipeline.tables import read_csv, read_table

BASE = """
[vessel]
radius_m = 0.011
length_m = 0.34
wall_thickness_m = 0.0009
young_modulus_pa = 1.0587e6
wall_viscosity_pa_s = 100.0
[fluid]
viscosity_pa_s = 3.5e-3
[inlet]
kind = "fourier"
frequency_hz = 1.0
mean_pa = 2000.0
cos_pa = [-2000.0]
[outlet]
kind = "table"
file = "outlet.csv"
periodic = true
[numerics]
duration_s = 0.5
"""

TABLE = "# synthetic test table\ntime_s,pressure_pa\n0.0,0.0\n0.25,1500.0\n0.5,2500.0\n0.75,1200.0\n1.0,0.0\n"


def _write(tmp_path: Path, text: str = BASE, table: str = TABLE) -> Path:
    (tmp_path / "outlet.csv").write_text(table)
    cfg = tmp_path / "sim.toml"
    cfg.write_text(text)
    return cfg


@pytest.fixture(scope="module")
def simulated(tmp_path_factory) -> tuple[Path, Path]:
    """(configuration, output folder) of one ``pipeline simulate`` of BASE, shared by the
    tests that only read it (a test that writes into it works on a copy)."""
    tmp = tmp_path_factory.mktemp("simulated")
    cfg = _write(tmp)
    out = tmp / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    return cfg, out


def _copy(folder: Path, to: Path) -> Path:
    shutil.copytree(folder, to)
    return to


def test_simulate_writes_the_contract_files(simulated):
    _, out = simulated
    probes = read_table(out / "probes.parquet")
    for col in ("time_s", "eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s"):
        assert col in probes
    times = probes["time_s"]
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.5)
    prof = read_table(out / "profiles_mid.parquet")
    assert list(prof) == ["time_s", "r_m", "vz_m_s", "vr_m_s"]
    assert np.array_equal(np.unique(prof["time_s"]), times)
    r0 = prof["r_m"][prof["time_s"] == times[-1]]
    assert r0[0] == 0.0 and r0[-1] == pytest.approx(0.011)
    # the units are in the table too, and the fields come labelled
    import pyarrow.parquet as pq

    assert pq.read_schema(out / "probes.parquet").field("flow_mid_m3_s").metadata == {b"unit": b"m^3/s"}
    ds = open_fields(out)
    assert ds["eta_m"].dims == ("field_time_s", "z_m") and ds["vz_m_s"].dims == ("field_time_s", "r_m", "zc_m")
    assert ds["eta_zt_m"].attrs["units"] == "m" and ds["time_s"].attrs["units"] == "s"
    assert np.array_equal(ds["time_s"].values, times)
    assert np.array_equal(ds["eta_zt_m"].sel(z_m=0.17, method="nearest").values, probes["eta_mid_m"])
    assert (out / "outlet.csv").exists() and (out / "summary.json").exists()
    assert not (out / "probes.csv").exists()  # CSV only when asked
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".pipeline-output"]


def test_streamed_files_equal_the_in_memory_result(simulated, tmp_path):
    """The run written as it goes holds exactly the arrays of the in-memory run."""
    from pipeline.config import load_config
    from pipeline.runs import simulate

    path, o = simulated
    cfg = load_config(path)
    res = simulate(cfg)
    probes = read_table(o / "probes.parquet")
    assert all(np.array_equal(probes[c], res.arrays.probes[c]) for c in res.arrays.probes)
    prof = read_table(o / "profiles_mid.parquet")
    assert np.array_equal(prof["vz_m_s"], res.vz_mid_m_s.ravel()) and np.array_equal(prof["r_m"], res.r_mid_m.ravel())
    ds = open_fields(o)
    assert np.array_equal(ds["eta_zt_m"].values, res.eta_zt_m)
    assert np.array_equal(ds["field_time_s"].values, res.field_time_s)
    for nc, arr in (("eta_m", "eta_field_m"), ("pressure_pa", "pressure_field_pa"), ("vz_m_s", "vz_field_m_s")):
        assert np.array_equal(ds[nc].values, getattr(res, arr)), nc
    assert np.array_equal(ds["vr_m_s"].values, res.vr_field_m_s)
    # and the in-memory result written afterwards gives the same tables, byte for byte
    write_result(res, cfg, tmp_path / "m")
    for name in ("probes.parquet", "profiles_mid.parquet", "fields.nc"):
        assert (tmp_path / "m" / name).read_bytes() == (o / name).read_bytes(), name


def test_csv_export_is_exact(simulated, tmp_path):
    cfg, out = simulated
    a, b = tmp_path / "a", _copy(out, tmp_path / "b")  # b: a run without --csv, exported after
    assert cli.main(["simulate", str(cfg), "--out", str(a), "--quiet", "--csv"]) == 0
    assert cli.main(["export", str(b), "--quiet"]) == 0
    for name, table in (("probes.csv", "probes.parquet"), ("profiles_mid.csv", "profiles_mid.parquet")):
        assert (a / name).read_bytes() == (b / name).read_bytes()
        with open(a / name) as fh:
            header = next(csv.reader(fh))
        back, ref = read_csv(a / name), read_table(a / table)
        assert header == list(ref) and all(np.array_equal(back[c], ref[c]) for c in ref)


def test_old_csv_layout_is_refused_with_how_to_redo_it(tmp_path, capsys):
    old = tmp_path / "old"
    old.mkdir()
    (old / "probes.csv").write_text("time_s,eta_mid_m\n0.0,0.0\n")
    assert cli.main(["export", str(old)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "probes.parquet" in err and "pipeline simulate" in err, err


def test_resolved_configuration_repeats_the_run(simulated, tmp_path):
    _, a = simulated
    b = tmp_path / "b"
    assert cli.main(["simulate", str(a / "config.resolved.toml"), "--out", str(b), "--quiet"]) == 0
    for name in ("probes.parquet", "profiles_mid.parquet", "fields.nc"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


BAD = [
    # (replace this, by this, text expected in the one-line error)
    ("radius_m = 0.011", "radius_m = -0.011", "[vessel] radius_m = -0.011"),
    ("wall_viscosity_pa_s = 100.0", "wall_viscosity_pa_s = 100.0\npoisson_ratio = 0.7", "poisson_ratio = 0.7"),
    ("viscosity_pa_s = 3.5e-3", "viscosity_pa_s = -1e-3", "[fluid] viscosity_pa_s"),
    ("young_modulus_pa = 1.0587e6", "young_modulus_pa = 1.0587e6\nyoungs_modulus = 3", "[vessel] youngs_modulus"),
    ("duration_s = 0.5", "duration_s = 0.5\ntime_step_s = 0.3", "duration_s = 0.5"),
    ("duration_s = 0.5", "duration_s = 0.5\noutput_interval_s = 1.0", "output_interval_s = 1.0"),
    ("duration_s = 0.5", "time_step_s = 1e-3", "duration_s missing"),
    ("[fluid]", "[fluids]", "[fluids]"),
    ('kind = "fourier"', 'kind = "sine"', "[inlet] kind = 'sine'"),
    ('file = "outlet.csv"', 'file = "nothere.csv"', "nothere.csv"),
    ("radius_m = 0.011", "radius_m = ", "valid TOML"),
    ("radius_m = 0.011", 'radius_m = "big"', "[vessel] radius_m = 'big'"),
    ("duration_s = 0.5", "duration_s = 0.5\naxial_elements = 15", "axial_elements = 15"),
    ("mean_pa = 2000.0", "mean_pa = nan", "mean_pa"),
]


@pytest.mark.parametrize("old,new,message", BAD)
def test_bad_configuration_gives_one_line_and_exit_2(tmp_path, capsys, old, new, message):
    cfg = _write(tmp_path, BASE.replace(old, new, 1))
    out = tmp_path / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert message in err, err
    assert str(cfg) in err or "csv" in err
    assert not out.exists()
    assert not list(tmp_path.glob(".out.tmp-*"))


TABLE_BAD = [
    ("time_s,pressure_pa\n0.0,0\n0.5,1\n0.4,2\n1.0,0\n", "time_s (line 4) = 0.4"),
    ("# comment\ntime_s,pressure_pa\n0.0,0\n0.5,nan\n1.0,0\n", "pressure_pa (line 4) = 'nan'"),
    ("time,pressure_pa\n0.0,0\n1.0,0\n", "column time_s"),
    ("time_s,pressure_pa\n0.0,0\n0.5\n1.0,0\n", "line 3"),
    ("time_s,pressure_pa\n0.0,0\n0.5,abc\n1.0,0\n", "'abc'"),
]


@pytest.mark.parametrize("table,message", TABLE_BAD)
def test_bad_table_names_file_row_and_value(tmp_path, capsys, table, message):
    cfg = _write(tmp_path, table=table)
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "outlet.csv" in err and message in err, err


def test_non_periodic_table_too_short_for_the_run(tmp_path, capsys):
    cfg = _write(
        tmp_path, BASE.replace("periodic = true", "periodic = false").replace("duration_s = 0.5", "duration_s = 2.0")
    )
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert "duration" in capsys.readouterr().err


def test_failed_run_keeps_the_earlier_result(simulated, tmp_path, capsys):
    out = _copy(simulated[1], tmp_path / "out")  # an earlier result of the pipeline
    before = (out / "probes.parquet").read_bytes()
    # a solution that turns non-finite: pressures so large that eta00^2 overflows
    huge = "time_s,pressure_pa\n0.0,0\n0.5,1e200\n1.0,0\n"
    cfg2 = tmp_path / "b"
    cfg2.mkdir()
    bad = _write(cfg2, table=huge)
    assert cli.main(["simulate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not finite" in err or "non-finite" in err, err
    assert (out / "probes.parquet").read_bytes() == before


def test_interrupted_run_leaves_nothing(tmp_path, monkeypatch, capsys):
    cfg = _write(tmp_path)

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("pipeline.model.Simulation.run", interrupt)
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 130
    assert not (tmp_path / "out").exists()
    with pytest.raises(RuntimeError):
        with atomic_directory(tmp_path / "d") as d:
            (d / "half.csv").write_text("x")
            raise RuntimeError("boom")
    assert not (tmp_path / "d").exists() and not list(tmp_path.glob(".d.tmp-*"))


def test_progress_only_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    quiet, tty = io.StringIO(), Tty()
    for stream in (quiet, tty):
        p = Progress("x", stream=stream, min_seconds=0.0)
        p(0.5)
        p.close()
    assert quiet.getvalue() == ""
    assert "50.0%" in tty.getvalue()


def test_module_entry_point_runs_and_stays_quiet_off_a_terminal(tmp_path):
    cfg = _write(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "pipeline", "simulate", str(cfg), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    # no progress off a terminal: only the run's regime warnings (this start-up is far outside it)
    assert all(line.startswith("pipeline simulate: warning: ") for line in proc.stderr.splitlines()), proc.stderr
    assert "steps" in proc.stdout


def test_out_folder_of_the_users_own_is_refused_not_emptied(simulated, tmp_path, capsys):
    cfg = _write(tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert cli.main(["simulate", str(cfg), "--out", str(mine)]) == 2
    assert "not written by the pipeline" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text() == "precious"
    # an earlier output of the pipeline is replaced
    out = _copy(simulated[1], tmp_path / "out")
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0


def test_python_api_returns_labelled_frames(tmp_path):
    """pipeline.simulate: probes as a DataFrame indexed by time_s, the profiles in long form,
    observe() with units in its keys, observe_probes() labelled."""
    import pipeline
    from pipeline.model import Simulation

    res = pipeline.simulate(_write(tmp_path))
    probes = res.probes
    assert probes.index.name == "time_s" and "eta_mid_m" in probes.columns and "time_s" not in probes.columns
    assert probes["eta_mid_m"].iloc[-1] == res.arrays.probes["eta_mid_m"][-1]
    prof = res.profiles
    assert list(prof.columns) == ["time_s", "r_m", "vz_m_s", "vr_m_s"]
    assert len(prof) == res.vz_mid_m_s.size  # the arrays stay attributes
    cfg = res.config
    sim = Simulation(cfg.problem, cfg.numerics, cfg.options)
    obs = sim.observe()
    assert {"eta_m", "pressure_pa", "flow_m3_s", "vz_m_s", "vr_m_s", "eta00_m", "flow10_m3_s"} <= set(obs)
    row = sim.observe_probes()
    assert set(row.values) == set(sim.probe_columns) and row.vz_mid_m_s.shape == row.r_m.shape


def test_list_names_the_experiments_and_datasets(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "boileau-common-carotid" in out and "question:" in out and "kinds: reported, simulated" in out


def test_every_option_has_help_and_no_markup():
    parser = cli.build_parser()
    subs = next(a for a in parser._actions if a.dest == "command").choices
    for name, sp in subs.items():
        for action in sp._actions:
            if action.dest != "help":
                assert action.help, (name, action.dest)
        assert "``" not in sp.format_help(), name
    assert "``" not in parser.format_help()


FREE_BOUNDARY = """
[vessel]
radius_m = 0.011
length_m = 0.34
wall_thickness_m = 0.0009
young_modulus_pa = 1.0587e6
[inlet]
kind = "fourier"
frequency_hz = 1.0
mean_pa = {mean}
cos_pa = [{c1}, {c2}]
sin_pa = [0.0, 0.0]
[outlet]
kind = "fourier"
frequency_hz = 1.0
mean_pa = {mean}
cos_pa = [{c1}, {c2}]
sin_pa = [0.0, 0.0]
[model]
formulation = "{formulation}"
pressure_law = "linear"
[numerics]
start = "rest"
duration_s = 0.3
axial_elements = 8
radial_nodes = 8
time_step_s = 1e-3
"""


def _fb(tmp_path, amp=2000.0, formulation="free-boundary"):
    cfg = tmp_path / "fb.toml"
    cfg.write_text(FREE_BOUNDARY.format(mean=1.5 * amp, c1=-2 * amp, c2=0.5 * amp, formulation=formulation))
    return cfg


def test_free_boundary_runs_from_the_command_line_and_reports_its_regime(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["simulate", str(_fb(tmp_path)), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["formulation"] == "free-boundary" and summary["regime"]["outside"] == []
    assert summary["regime"]["delta"] > 0 and summary["regime"]["womersley"] == pytest.approx(14.74, rel=1e-3)
    resolved = (out / "config.resolved.toml").read_text()
    assert 'formulation = "free-boundary"' in resolved and "corrections = []" in resolved
    prof = read_table(out / "profiles_mid.parquet")
    eta = read_table(out / "probes.parquet")["eta_mid_m"]
    # the profile's last node is on the moving wall R + eta
    walls = prof["r_m"][7::8]
    assert np.allclose(walls, 0.011 + eta, rtol=1e-12)


@pytest.mark.parametrize(
    "amp, formulation, message",
    [
        (2000.0, "moving", '[model] formulation = \'moving\': expected one of ["expansion", "free-boundary"]'),
        (-1.0e5, "free-boundary", "the wall collapsed (R + eta <= 0) at z = "),
    ],
)
def test_free_boundary_failures_are_one_line_exit_2_and_leave_nothing(tmp_path, capsys, amp, formulation, message):
    out = tmp_path / "out"
    assert cli.main(["simulate", str(_fb(tmp_path, amp, formulation)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message.replace('"', "'") in err.replace('"', "'") and err.count("\n") == 1
    assert not out.exists() and not list(tmp_path.glob(".out*"))


def test_screenshot_without_a_vulkan_driver_names_the_package(tmp_path, monkeypatch, capsys):
    """Without a Vulkan driver the headless viewer cannot render: one line naming Debian's
    mesa-vulkan-drivers, not a transport error."""
    from pipeline import screenshot

    monkeypatch.setattr(screenshot, "VULKAN_ICD_DIRS", (str(tmp_path / "none"),))
    monkeypatch.delenv("VK_ICD_FILENAMES", raising=False)
    monkeypatch.delenv("VK_DRIVER_FILES", raising=False)
    (tmp_path / "recording.rrd").write_bytes(b"")
    assert cli.main(["screenshot", str(tmp_path)]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "mesa-vulkan-drivers" in err and "Vulkan" in err, err


def test_a_step_that_does_not_divide_the_period_warns_that_the_run_starts_from_rest(tmp_path, capsys):
    """The periodic start needs the period to be whole steps: a given step that is not says
    so (once, naming the step and one that would do) instead of silently starting from rest;
    a start from rest the file asks for says nothing."""
    from helpers import USER_SIM

    from pipeline.config import load_config

    odd = USER_SIM.replace("duration_s = 2.0", "duration_s = 2.6").replace("time_step_s = 0.01", "time_step_s = 0.0026")
    cfg = tmp_path / "odd.toml"
    cfg.write_text(odd)
    loaded = load_config(cfg)
    assert loaded.numerics.start == "rest" and len(loaded.notes) == 1
    capsys.readouterr()
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "starts from rest" in line]
    assert len(err) == 1 and "0.0026" in err[0] and "time_step_s" in err[0], err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert any("starts from rest" in w for w in summary["warnings"])
    chosen = odd.replace("[numerics]\n", '[numerics]\nstart = "rest"\n')
    cfg.write_text(chosen)
    assert load_config(cfg).notes == ()
    whole = USER_SIM
    cfg.write_text(whole)
    assert load_config(cfg).numerics.start == "periodic" and load_config(cfg).notes == ()
