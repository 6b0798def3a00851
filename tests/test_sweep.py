"""Sweeps: local pool and Dask agree, interrupted sweeps resume exactly, failures are data,
Sobol indices are right on functions with known answers, bad input exits 2."""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import cli
from pipeline.sweep.sensitivity import sobol_indices

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"


def _sweep(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    f = tmp_path / name
    f.write_text(f'[sweep]\nbase = "{BASE}"\n' + body)
    return f


GRID = """[sweep.grid]
"vessel.young_modulus_pa" = [0.9e6, 1.1e6]
"vessel.wall_viscosity_pa_s" = [0.0, 500.0]
"numerics.duration_s" = [2.0]
"""


def _table(folder: Path) -> pd.DataFrame:
    return pd.read_parquet(folder / "results.parquet").drop(columns=["run_time_s"])


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory) -> tuple[Path, Path]:
    """(sweep file, results folder) of GRID at its defaults (each point on its periodic orbit)
    on the local pool with one worker; the tests only read the folder."""
    tmp = tmp_path_factory.mktemp("grid")
    s = _sweep(tmp, GRID)
    assert cli.main(["sweep", str(s), "--out", str(tmp / "pool"), "--workers", "1", "--quiet"]) == 0
    return s, tmp / "pool"


def test_local_pool_and_dask_give_identical_results(grid_sweep, tmp_path):
    """The same table from the local pool (one worker) and from Dask (a LocalCluster of two:
    the points spread over workers; the pool's two-worker table is the resumed sweep's
    reference below)."""
    pytest.importorskip("distributed")
    s, pool = grid_sweep
    assert (
        cli.main(
            ["sweep", str(s), "--out", str(tmp_path / "dask"), "--scheduler", "local", "--workers", "2", "--quiet"]
        )
        == 0
    )
    a, b = _table(pool), _table(tmp_path / "dask")
    assert len(a) == 4 and (a["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b)
    # the bare-simulation metrics: min, max, mean over the last cycle of every probe column
    for col in ("eta_mid_m.max", "pressure_mid_pa.mean", "flow_mid_m3_s.min"):
        assert col in a.columns
    stiff = a.sort_values("vessel.young_modulus_pa")
    assert stiff["eta_mid_m.max"].iloc[0] > stiff["eta_mid_m.max"].iloc[-1]  # softer wall, larger displacement
    assert (pool / "results.csv").exists()


def test_batched_sweep_numbers_equal_pipeline_simulate_point_by_point(grid_sweep, tmp_path):
    """A sweep runs its points in batches; each point's numbers are those of `pipeline
    simulate` of the same configuration: exactly when stepped (keeping only the last two
    periods), to round-off from the periodic orbit without steps (the default of a periodic
    start), whose numbers are those of the stepped sweep to the same round-off."""
    from pipeline.runfolder import read_simulation_tables

    s = _sweep(tmp_path, "stepped = true\n" + GRID)
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "sw"), "--workers", "1", "--quiet"]) == 0
    table = _table(tmp_path / "sw")
    fast = _table(grid_sweep[1])  # the same grid on its periodic orbits
    stats = [c for c in table.columns if c.endswith((".min", ".max", ".mean"))]
    assert len(stats) == 45 and (fast["status"] == "ok").all()
    for col in stats:
        # round-off: what 400 Crank-Nicolson steps from the periodic state drift from the orbit
        # (measured 1e-11 of the column's largest value; eta10 and flow10, themselves small, the most)
        family = [c for c in stats if c.rsplit(".", 1)[0] == col.rsplit(".", 1)[0]]
        scale = np.abs(table[family].to_numpy()).max()
        assert np.abs(fast[col] - table[col]).max() <= 1e-9 * scale, col
    for _, row in table.iterrows():
        text = re.sub(
            r"(?m)^young_modulus_pa = .*$", f"young_modulus_pa = {row['vessel.young_modulus_pa']!r}", BASE.read_text()
        )
        text = re.sub(
            r"(?m)^wall_viscosity_pa_s = .*$", f"wall_viscosity_pa_s = {row['vessel.wall_viscosity_pa_s']!r}", text
        )
        cfg = tmp_path / "point.toml"
        cfg.write_text(text)
        out = tmp_path / "point"
        assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
        probes, _ = read_simulation_tables(out)
        last = probes["time_s"] > probes["time_s"][-1] - 1.0 + 1e-9
        for col in ("eta_mid_m", "pressure_mid_pa", "flow_outlet_m3_s", "vz_axis_mid_m_s"):
            x = probes[col][last]
            assert row[f"{col}.max"] == x.max() and row[f"{col}.min"] == x.min(), col
            assert row[f"{col}.mean"] == float(np.mean(x)), col


def test_points_solved_together_are_each_point_run_alone(monkeypatch):
    """run_batch solves the orbits of points sharing a grid together (in chunks): each
    point's metrics equal those of the point run alone exactly, with elastic and viscoelastic
    walls (two groups) and chunks of two; a bad point fails alone, with its own message."""
    from pipeline.sweep import tasks

    monkeypatch.setattr(tasks, "ORBIT_CHUNK", 2)
    points = [
        {"vessel.young_modulus_pa": 0.9e6, "vessel.wall_viscosity_pa_s": 0.0},
        {"vessel.young_modulus_pa": 1.2e6, "vessel.wall_viscosity_pa_s": 300.0},
        {"vessel.young_modulus_pa": -1.0, "vessel.wall_viscosity_pa_s": 300.0},
        {"vessel.young_modulus_pa": 1.0e6, "vessel.wall_viscosity_pa_s": 800.0},
        {"vessel.young_modulus_pa": 1.1e6, "vessel.wall_viscosity_pa_s": 0.0},
        {"vessel.young_modulus_pa": 1.3e6, "vessel.wall_viscosity_pa_s": 50.0},
    ]
    together = tasks.run_batch(str(BASE), "simulation", points)
    for pt, rec in zip(points, together, strict=True):
        alone = tasks.run_point(str(BASE), "simulation", pt)
        assert (rec["status"], rec["error"]) == (alone["status"], alone["error"]), pt
        assert rec["metrics"] == alone["metrics"], pt
    assert [r["status"] for r in together] == ["ok", "ok", "failed", "ok", "ok", "ok"]
    assert "young_modulus" in together[2]["error"]


def test_a_point_outside_the_rules_is_refused_before_anything_runs(tmp_path, capsys):
    """Every point is checked against the rules of `pipeline simulate` when the sweep is
    loaded: an odd axial_elements stops the sweep with one line, before the folder exists."""
    s = _sweep(tmp_path, '[sweep.grid]\n"numerics.axial_elements" = [16, 15]\n"numerics.duration_s" = [1.0]\n')
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "axial_elements" in err and "even" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_interrupted_sweep_resumes_without_loss_or_repetition(tmp_path):
    body = (
        '[sweep.grid]\n"vessel.young_modulus_pa" = [0.8e6, 0.9e6, 1.0e6, 1.1e6, 1.2e6, 1.3e6, 1.4e6, 1.5e6]\n'
        '"numerics.duration_s" = [4.0]\n'
    )
    s = _sweep(tmp_path, body)
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "pipeline", "sweep", str(s), "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "points").glob("*.json"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("*.json")}
    assert 2 <= len(stored) < 8, stored
    for p in (out / "points").glob("*.json"):
        json.loads(p.read_text())  # every stored point is complete
    assert cli.main(["sweep", str(s), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("*.json")}
    assert len(after) == 8
    assert all(after[k] == v for k, v in stored.items())  # nothing computed twice
    ref = tmp_path / "ref"
    assert cli.main(["sweep", str(s), "--out", str(ref), "--workers", "2", "--quiet"]) == 0
    pd.testing.assert_frame_equal(_table(out), _table(ref))


def test_a_batch_is_stored_in_one_file_and_a_damaged_one_is_computed_again(tmp_path, capsys):
    """Batches of several points are stored one file each (`<first key>+<n>.json`, every
    record with its key); a damaged batch file is removed and only its points computed
    again, the other files untouched, the table the same as before."""
    body = '[sweep.grid]\n"vessel.young_modulus_pa" = [' + ", ".join(f"{0.8e6 + 2e4 * i}" for i in range(32)) + "]\n"
    s = _sweep(tmp_path, body)
    out = tmp_path / "o"
    argv = ["sweep", str(s), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 0
    first = _table(out)
    files = sorted((out / "points").glob("*.json"))
    assert len(files) == 8 and all(f.stem.endswith("+4") for f in files)
    doc = json.loads(files[0].read_text())
    assert len(doc["records"]) == 4 and all(len(r["key"]) == 16 and r["status"] == "ok" for r in doc["records"])
    before = {f.name: f.stat().st_mtime_ns for f in files[1:]}
    files[0].write_text(files[0].read_text()[:100])  # truncated
    capsys.readouterr()
    assert cli.main(argv[:-1]) == 0
    assert "1 stored point file(s) damaged" in capsys.readouterr().err
    after = sorted((out / "points").glob("*.json"))
    # the damaged file gone, its four points now stored one per file (a batch of one each)
    assert files[0] not in after and len(after) == 7 + 4
    assert all(f.stat().st_mtime_ns == before[f.name] for f in after if f.name in before)
    pd.testing.assert_frame_equal(_table(out), first)


def test_sobol_indices_of_known_functions():
    rng = np.random.default_rng(0)
    x = rng.uniform([0.0, 10.0], [2.0, 30.0], size=(400, 2))
    u = 2 * (x - [0.0, 10.0]) / [2.0, 20.0] - 1
    # additive: y = 3 u1 + P2(u2); variances 9 * 1/3 and 1 * 1/5 (Legendre, uniform)
    y = 3 * u[:, 0] + 0.5 * (3 * u[:, 1] ** 2 - 1)
    s = sobol_indices(x, y, [(0.0, 2.0), (10.0, 30.0)])
    v1, v2 = 9 / 3, 1 / 5
    assert s["first"] == pytest.approx([v1 / (v1 + v2), v2 / (v1 + v2)], abs=1e-9)
    assert s["total"] == pytest.approx(s["first"], abs=1e-9)
    assert s["r2"] == pytest.approx(1.0)
    # pure interaction: y = u1 u2 has no first-order effect, total 1 for both
    s = sobol_indices(x, u[:, 0] * u[:, 1], [(0.0, 2.0), (10.0, 30.0)])
    assert s["first"] == pytest.approx([0.0, 0.0], abs=1e-9) and s["total"] == pytest.approx([1.0, 1.0], abs=1e-9)


def test_sampled_sweep_writes_sensitivity(tmp_path):
    body = (
        '[sweep.sample]\nmethod = "latin-hypercube"\nn = 12\nseed = 3\n[sweep.sample.ranges]\n'
        '"vessel.young_modulus_pa" = [0.8e6, 1.2e6]\n"vessel.wall_thickness_m" = [0.0008, 0.001]\n'
    )
    s = _sweep(tmp_path, body)
    base_short = tmp_path / "short.toml"
    base_short.write_text(BASE.read_text().replace("duration_s = 10.0", "duration_s = 2.0"))
    s.write_text(s.read_text().replace(str(BASE), str(base_short)))
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 0
    sens = json.loads((tmp_path / "o" / "sensitivity.json").read_text())
    eta = sens["eta_mid_m.max"]
    assert eta["parameters"] == ["vessel.young_modulus_pa", "vessel.wall_thickness_m"]
    assert all(0 <= v <= 1 for v in eta["first"] + eta["total"]) and eta["r2"] > 0.99
    report = (tmp_path / "o" / "report.md").read_text()
    assert "Sobol indices" in report and "eta_mid_m.max" in report


BAD = [
    ('[sweep.grid]\n"vessel.youngs_modulus" = [1e6]\n', "vessel.youngs_modulus"),
    ('[sweep.grid]\n"vessel.radius_m" = [0.01, -0.01]\n', "radius_m"),
    (
        '[sweep.sample]\nmethod = "sobol"\nn = 8\nseed = 1\n[sweep.sample.ranges]\n'
        '"vessel.poisson_ratio" = [0.3, 0.7]\n',
        "poisson_ratio",
    ),
    ('[sweep.sample]\nmethod = "random"\nn = 8\nseed = 1\n', "method"),
]


@pytest.mark.parametrize("body,message", BAD)
def test_bad_sweep_exits_2(tmp_path, capsys, body, message):
    s = _sweep(tmp_path, body)
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err, err


def test_folder_of_another_sweep_is_refused(tmp_path, capsys):
    a = _sweep(tmp_path, '[sweep.grid]\n"numerics.duration_s" = [1.0]\n', "a.toml")
    b = _sweep(tmp_path, '[sweep.grid]\n"numerics.duration_s" = [2.0]\n', "b.toml")
    assert cli.main(["sweep", str(a), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 0
    assert cli.main(["sweep", str(b), "--out", str(tmp_path / "o")]) == 2
    assert "different sweep" in capsys.readouterr().err


def test_unreachable_scheduler_fails_fast(tmp_path, capsys, monkeypatch):
    """A refused connection is retried until the connect timeout, then one line: a timeout of
    1 s (instead of the default 10 s) takes the same path."""
    pytest.importorskip("distributed")
    from pipeline.sweep import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 1)
    s = _sweep(tmp_path, '[sweep.grid]\n"numerics.duration_s" = [1.0]\n')
    t0 = time.monotonic()
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert time.monotonic() - t0 < 60
    err = capsys.readouterr().err
    assert "no Dask scheduler answered within 1 s" in err, err  # the connect timeout, not the probe's bound


def test_a_scheduler_without_dask_installed_is_one_line(tmp_path, capsys, monkeypatch):
    """Without Dask's distributed installed, a scheduler address is refused at once with the
    extra to install (found without importing it: no probe is started)."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    s = _sweep(tmp_path, '[sweep.grid]\n"numerics.duration_s" = [1.0]\n')
    assert cli.main(["sweep", str(s), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "pip install 'arterial-fsi-pipeline[dask]'" in err, err
    assert not (tmp_path / "o").exists()


def test_calibration_by_simulation_recovers_a_known_modulus(tmp_path):
    """Synthetic target made by the model at E = 1.1e6 Pa; the fit over simulations run on
    the sweep executor must return it."""
    from pipeline.sweep.calibrate import calibrate_by_simulation
    from pipeline.sweep.tasks import run_point

    base = tmp_path / "short.toml"
    base.write_text(BASE.read_text().replace("duration_s = 10.0", "duration_s = 2.0"))
    target = run_point(str(base), "simulation", {"vessel.young_modulus_pa": 1.1e6})["metrics"]["eta_mid_m.max"]
    fit = calibrate_by_simulation(
        str(base), "simulation", "vessel.young_modulus_pa", "eta_mid_m.max", target, 1e-6, 0.8e6, 1.4e6, 7, None, 1
    )
    assert fit.value == pytest.approx(1.1e6, rel=2e-3)
    assert fit.sigma > 0 and fit.residual_rms < 1e-2 * target


def _loopback_server(reply: bytes | None):
    """A loopback TCP server that accepts and never answers (``reply`` None) or answers with
    bytes that are not Dask's; returns (address, stop)."""
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    srv.settimeout(0.2)
    stop = threading.Event()
    held = []

    def serve():
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            held.append(conn)
            if reply is not None:
                with contextlib.suppress(OSError):
                    conn.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()

    def close():
        stop.set()
        for c in held:
            c.close()
        srv.close()

    return f"tcp://127.0.0.1:{srv.getsockname()[1]}", close


@pytest.mark.parametrize(
    "reply", [None, b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nok" + b"\xff" * 64], ids=["silent", "not-dask"]
)
def test_a_peer_that_is_not_a_dask_scheduler_is_refused_in_bounded_time(tmp_path, capsys, monkeypatch, reply):
    pytest.importorskip("distributed")
    from pipeline.sweep import executors

    if reply is None:  # a peer that never answers costs the whole bound: a short one proves it as well
        monkeypatch.setattr(executors, "PROBE_TIMEOUT_S", 2)
    PROBE_TIMEOUT_S = executors.PROBE_TIMEOUT_S
    s = _sweep(tmp_path, '[sweep.grid]\n"numerics.duration_s" = [1.0]\n')
    address, close = _loopback_server(reply)
    try:
        t0 = time.monotonic()
        rc = cli.main(["sweep", str(s), "--out", str(tmp_path / "o"), "--scheduler", address, "--quiet"])
        took = time.monotonic() - t0
    finally:
        close()
    err = capsys.readouterr().err
    assert rc == 2 and "no Dask scheduler answered" in err and err.count("\n") == 1
    assert took < PROBE_TIMEOUT_S + 10
    assert not (tmp_path / "o").exists()  # nothing created before the scheduler answered
