"""Recordings: read back with rerun's own reader and with two MCAP readers, values equal to
the run's files, deterministic, and written atomically."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rerun.chunk import RrdReader

from pipeline import cli
from pipeline.recording import load_run, record_run
from pipeline.recording.rerun_writer import DISPLAY

ROOT = Path(__file__).resolve().parent.parent
RERUN = shutil.which("rerun") or str(Path(__import__("sys").executable).parent / "rerun")
NODE_READER = ROOT / "tools" / "mcap-js" / "read.mjs"


@pytest.fixture(scope="module")
def run_dir(main_job):
    return main_job / "elastic-vs-viscoelastic"


@pytest.fixture(scope="module")
def small_run_dir(main_job):
    """The smallest shipped run (one simulation): for the tests that record a copy again."""
    return main_job / "armentano-human-femoral"


def _rrd_series(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """entity -> (times [s], scalars) of every temporal scalar entity."""
    parts: dict[str, list] = {}
    for ch in RrdReader(path).store().stream():
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        if "Scalars:scalars" not in names or "time" not in names:
            continue
        t = np.array([x.value for x in rb.column("time").to_pandas()], dtype=np.int64) / 1e9
        v = np.array([row[0] for row in rb.column("Scalars:scalars").to_pylist()])
        parts.setdefault(ch.entity_path, []).append((t, v))
    out = {}
    for ent, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[ent] = (t[order], v[order])
    return out


def test_rrd_holds_the_runs_values(run_dir):
    content = load_run(run_dir)
    series = _rrd_series(run_dir / "recording.rrd")
    for label, sim in content.simulations.items():
        t, v = series[f"/pressure/simulated/{label}/pressure_mid_pa"]
        assert np.allclose(t, sim.time_s, rtol=0, atol=2e-9)  # rerun stores integer nanoseconds
        # in the viewer's units (mmHg, mm), scaled once from the run's SI values
        assert np.array_equal(v, sim.probes["pressure_mid_pa"] * DISPLAY["pressure"][1])
        assert DISPLAY["pressure"][0] == "mmHg" and DISPLAY["diameter"] == ("mm", 1e3)
        _, d = series[f"/diameter/simulated/{label}/diameter_mid_m"]
        assert np.array_equal(d, sim.probes["diameter_mid_m"] * 1e3)
        _, q = series[f"/flow/simulated/{label}/flow_inlet_m3_s"]  # the inlet flow is recorded too
        assert np.array_equal(q, sim.probes["flow_inlet_m3_s"] * 1e6)
    entries = RrdReader(run_dir / "recording.rrd").recordings()
    assert entries[0].application_id == "arterial-fsi-elastic-vs-viscoelastic"
    assert entries[0].recording_id == json.loads((run_dir / "run.json").read_text())["run_id"]
    assert RrdReader(run_dir / "recording.rrd").blueprints(), "no default blueprint embedded"
    static = {ch.entity_path for ch in RrdReader(run_dir / "recording.rrd").store().stream() if ch.is_static}
    assert {"/metrics", "/provenance"} <= static
    assert any(p.startswith("/fields/viscoelastic/eta_zt") for p in static)
    # the fields as pictures with axes and a colour scale, drawn from the run's own values
    assert {"/field_maps/viscoelastic/eta_zt", "/field_maps/viscoelastic/vz_rt"} <= static
    assert any(p.startswith("/loops/pressure_diameter/viscoelastic") for p in static)


def test_a_field_map_draws_the_field_it_is_given(run_dir):
    """The picture of η(z, t) changes where the field does: a field of zeros and one with a
    bump give different pictures of the right size, both with axes (non-background pixels
    outside the plotted area)."""
    from pipeline.recording.field_maps import field_map
    from pipeline.runfolder import load_run

    sim = next(iter(load_run(run_dir).simulations.values()))
    judged = sim.last_cycle()
    flat = field_map(sim, judged, "eta_zt")
    assert flat.shape == (360, 560, 3) and flat.dtype == np.uint8
    sim.eta_zt_m = np.zeros_like(sim.eta_zt_m)
    zero = field_map(sim, judged, "eta_zt")
    assert zero.shape == flat.shape and not np.array_equal(zero, flat)
    assert (flat[:, :40] < 200).any()  # the y axis' labels at the left margin


def test_a_field_map_colours_each_pixel_by_the_sample_nearest_it(run_dir):
    """Inside its frame, each pixel of a field map has the colour of the field's sample nearest
    the pixel's centre in time and in z (as matplotlib's pcolormesh(shading="nearest") draws
    it), on matplotlib's viridis over the field's range; and a picture depends on its field
    only (drawn again after another field, it is the same)."""
    import dataclasses

    from matplotlib import colormaps

    from pipeline.recording import field_maps
    from pipeline.recording.network_view import colour_scale
    from pipeline.runfolder import load_run

    sim = next(iter(load_run(run_dir).simulations.values()))
    judged = sim.last_cycle()
    pic = field_maps.field_map(sim, judged, "eta_zt")
    left, top, right, bottom = field_maps.plot_box(560, 360)
    t = sim.time_s[judged] - sim.time_s[judged][0]
    z = sim.z_m * 1e3
    values = sim.eta_zt_m[judged] * 1e3
    # the cells' outer edges lie half a spacing beyond the first and last samples
    t_lo, t_hi = t[0] - (t[1] - t[0]) / 2, t[-1] + (t[-1] - t[-2]) / 2
    z_lo, z_hi = z[0] - (z[1] - z[0]) / 2, z[-1] + (z[-1] - z[-2]) / 2
    tc = t_lo + (np.arange(left, right) - left + 0.5) * (t_hi - t_lo) / (right - left)
    zc = z_hi - (np.arange(top, bottom) - top + 0.5) * (z_hi - z_lo) / (bottom - top)
    i = np.abs(tc[:, None] - t[None, :]).argmin(axis=1)
    k = np.abs(zc[:, None] - z[None, :]).argmin(axis=1)
    expected = colour_scale(values[i][:, k].T, values.min(), values.max())
    assert np.array_equal(pic[top:bottom, left:right], expected)
    # colour_scale is matplotlib's viridis (a table of its 256 colours)
    u = np.random.default_rng(0).uniform(-0.5, 1.5, 10_000)
    viridis = (255 * colormaps["viridis"](np.clip(u, 0, 1))[:, :3] + 0.5).astype(np.uint8)
    assert np.array_equal(colour_scale(u, 0.0, 1.0), viridis)
    other = dataclasses.replace(sim, eta_zt_m=-3.0 * sim.eta_zt_m, z_m=2.0 * sim.z_m, time_s=0.5 * sim.time_s)
    assert not np.array_equal(field_maps.field_map(other, judged, "eta_zt"), pic)
    assert np.array_equal(field_maps.field_map(sim, judged, "eta_zt"), pic)


def test_rerun_cli_verifies_the_file(run_dir):
    proc = subprocess.run([RERUN, "rrd", "verify", str(run_dir / "recording.rrd")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_mcap_counts_values_and_metadata(run_dir):
    content = load_run(run_dir)
    counts: dict[str, int] = {}
    first: dict[str, dict] = {}
    last_time = -1
    with open(run_dir / "recording.mcap", "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"jsonschema"}
        assert {c.message_encoding for c in summary.channels.values()} == {"json"}
        for _schema, channel, msg in reader.iter_messages(log_time_order=False):
            assert msg.log_time >= last_time
            last_time = msg.log_time
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            first.setdefault(channel.topic, json.loads(msg.data))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    for label, sim in content.simulations.items():
        n = sim.time_s.size
        for col in (
            "pressure_inlet_pa",
            "pressure_mid_pa",
            "pressure_outlet_pa",
            "diameter_mid_m",
            "flow_mid_m3_s",
            "vz_axis_mid_m_s",
        ):
            assert counts[f"/simulated/{label}/{col}"] == n
        assert counts[f"/simulated/{label}/profile_mid"] == n
        msg = first[f"/simulated/{label}/profile_mid"]
        assert msg["r_m"] == sim.r_m.tolist() and msg["vz_m_s"] == sim.vz_mid_m_s[0].tolist()
        assert first[f"/simulated/{label}/pressure_mid_pa"]["value"] == sim.probes["pressure_mid_pa"][0]
        assert first[f"/simulated/{label}/pressure_mid_pa"]["timestamp"] == {"sec": 0, "nsec": 0}
    assert any(k.startswith("metric/") for k in meta)
    assert "provenance" in meta and meta["provenance"]["rerun_sdk"].count(".") == 2  # plain text, not JSON
    m0 = meta[next(k for k in meta if k.startswith("metric/"))]
    assert not m0["value"].startswith('"') and m0["result"] in ("pass", "FAIL", "not judged", "FAIL (known gap)")


@pytest.mark.skipif(shutil.which("node") is None, reason="Node.js is not installed")
def test_independent_reader_reads_the_same_file(run_dir):
    if not (NODE_READER.parent / "node_modules").exists():
        pytest.skip("npm dependencies of tools/mcap-js not installed (make test installs them)")
    proc = subprocess.run(["node", str(NODE_READER), str(run_dir / "recording.mcap")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    js = json.loads(proc.stdout)
    with open(run_dir / "recording.mcap", "rb") as fh:
        py = {}
        for _s, ch, _m in make_reader(fh).iter_messages():
            py[ch.topic] = py.get(ch.topic, 0) + 1
    assert js["counts"] == py
    assert js["ordered"] is True
    assert "provenance" in js["metadata"]


def test_recording_twice_is_identical(small_run_dir, tmp_path):
    run_dir = small_run_dir
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    assert cli.main(["record", str(copy), "--quiet"]) == 0
    proc = subprocess.run(
        [RERUN, "rrd", "compare", str(run_dir / "recording.rrd"), str(copy / "recording.rrd")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr

    def messages(path):
        with open(path, "rb") as fh:
            return [(ch.topic, m.log_time, m.data) for _s, ch, m in make_reader(fh).iter_messages()]

    assert messages(run_dir / "recording.mcap") == messages(copy / "recording.mcap")


def test_failed_recording_keeps_the_good_one(small_run_dir, tmp_path, monkeypatch):
    run_dir = small_run_dir
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    good = (copy / "recording.mcap").read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr("pipeline.recording.record.write_mcap", boom)
    with pytest.raises(RuntimeError):
        record_run(copy)
    assert (copy / "recording.mcap").read_bytes() == good
    assert not list(copy.glob(".recording.*.tmp-*"))


def test_background_recorder_reports_a_bad_folder_with_its_name(tmp_path):
    from pipeline.background import BackgroundRecorder
    from pipeline.errors import ConfigError

    with BackgroundRecorder() as rec:
        rec.submit(tmp_path)  # empty: not a finished run
        with pytest.raises(ConfigError, match=str(tmp_path)):
            rec.finish()
    assert not list(tmp_path.iterdir())


def test_user_errors_survive_pickling():
    """Errors raised in the recording worker reach the user with their message."""
    import pickle

    from pipeline.errors import MISSING, ConfigError
    from pipeline.model.errors import ParameterError

    for err in (
        ConfigError("a.toml", "[vessel] radius_m", -1.0, "a length > 0 m"),
        ConfigError("b.csv", "column time_s", MISSING, "present"),
        ParameterError("radius_m", -1.0, "> 0"),
    ):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err) and str(back) == str(err)
    assert "missing" in str(pickle.loads(pickle.dumps(ConfigError("b.csv", "x", MISSING, "y"))))


def test_every_judged_reference_is_drawn_in_both_recordings(main_job):
    """Side by side: every number an experiment is judged against stands in the .rrd (beside
    its probe, or over its reference in /judged) and as a /measured or /reference channel in
    the .mcap; fields carry their value range; the blueprint opens on the judged cycle."""
    import pipeline.recording.foxglove_layout  # noqa: F401  (the layout is written beside the MCAP)

    for folder in sorted(p for p in main_job.iterdir() if (p / "recording.rrd").exists()):
        doc = json.loads((folder / "metrics.json").read_text())
        refs = [m for m in doc["metrics"] if m["reference"] and m["reference"].get("value")]
        store = list(RrdReader(folder / "recording.rrd").store().stream())
        paths = {ch.entity_path for ch in store}
        with open(folder / "recording.mcap", "rb") as fh:
            topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
        for m in refs:
            assert any(p.endswith(f"/measured/{m['id']}") or p.startswith(f"/judged/{m['id']}/") for p in paths), (
                folder.name,
                m["id"],
            )
            assert any(t.endswith(f"/{m['id']}") and t.split("/")[1] in ("measured", "reference") for t in topics), (
                folder.name,
                m["id"],
            )
        for ch in store:
            if "/fields/" in ch.entity_path:
                rb = ch.to_record_batch()
                lo, hi = rb.column("Tensor:value_range").to_pylist()[0][0]
                assert hi > lo
        timelines = {n for ch in store if not ch.is_static for n in ch.to_record_batch().schema.names}
        assert {"time", "cycle"} <= timelines
        layout = json.loads((folder / "foxglove-layout.json").read_text())
        plotted = {p["value"].rsplit(".", 1)[0] for c in layout["configById"].values() for p in c["paths"]}
        assert plotted <= topics and any(t.startswith("/simulated/") for t in plotted)


def test_the_judged_bars_are_each_metrics_score_over_its_threshold(main_job):
    """/judged_bars of the bifurcation: one bar per judged metric, from the threshold line to
    log10(score / threshold) on the frame's scale, in its verdict's colour."""
    from pipeline.display import judged_ratio, verdict_colour

    folder = main_job / "boileau-aortic-bifurcation"
    doc = json.loads((folder / "metrics.json").read_text())
    judged = [(m, judged_ratio(m)) for m in doc["metrics"] if judged_ratio(m) is not None]
    assert len(judged) > 10 and any(m["passed"] is False for m, _ in judged)
    rb = next(
        ch.to_record_batch()
        for ch in RrdReader(folder / "recording.rrd").store().stream()
        if ch.entity_path == "/judged_bars/bars"
    )
    strips = rb.column("LineStrips2D:strips").to_pylist()[0]
    colours = rb.column("LineStrips2D:colors").to_pylist()[0]
    assert len(strips) == len(colours) == len(judged)
    x = np.log10(np.clip([r for _, r in judged], 1e-3, 1e3))
    starts = np.array([s[0][0] for s in strips])
    ends = np.array([s[1][0] for s in strips])
    assert np.ptp(starts) < 1e-6  # every bar starts on the threshold line
    scale = (ends - starts)[np.abs(x) > 1e-2] / x[np.abs(x) > 1e-2]
    assert np.allclose(scale, scale[0], rtol=1e-5) and scale[0] > 0  # lengths in proportion to the log ratio
    for (m, _), c in zip(judged, colours, strict=True):
        hexc = verdict_colour(m)
        assert c == (int(hexc[1:3], 16) << 24) | (int(hexc[3:5], 16) << 16) | (int(hexc[5:7], 16) << 8) | 255


def _viewer_runs() -> str | None:
    """Why the headless viewer cannot run here (None when it can)."""
    from pipeline.screenshot import viewer

    exe = viewer()
    if exe is None:
        return "the rerun viewer is not installed"
    import glob

    if not glob.glob("/usr/share/vulkan/icd.d/*.json"):
        return "no Vulkan driver (Debian: mesa-vulkan-drivers) for the headless viewer"
    return None


@pytest.mark.skipif(_viewer_runs() is not None, reason=str(_viewer_runs()))
def test_screenshot_shows_the_data(user_finished_run, tmp_path, capsys):
    """A user's run folder (conftest: made early, beside the shipped run): the headless viewer
    waits some seconds for its start-up notices to go, which would idle a worker at the end of
    the session if it had to wait for the shipped run first."""
    from pipeline.screenshot import MAX_NOTICE, MIN_COLOURED, coloured_fraction, notice_fraction

    out = tmp_path / "shot.png"
    assert cli.main(["screenshot", str(user_finished_run / "bench-a"), "--out", str(out), "--quiet"]) == 0
    assert out.exists() and coloured_fraction(out) > MIN_COLOURED
    assert notice_fraction(out) <= MAX_NOTICE  # no notice over the data
    assert not list(tmp_path.glob(".shot.png.tmp-*"))
    assert cli.main(["screenshot", str(tmp_path), "--quiet"]) == 2  # no recording there: one line, exit 2
    assert "no recording" in capsys.readouterr().err


def test_units_are_right_in_both_recordings(main_job):
    """The unit of every probe channel's schema and of every time-series view is the column's
    own (one unit table, pipeline.units): m^3/s for a flow, m/s for a velocity, Pa for a pressure."""
    from pipeline.units import unit_of_column

    folder = main_job / "texas-heart-latex-tube"
    with open(folder / "recording.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    schemas = {s.id: json.loads(s.data) for s in summary.schemas.values()}
    seen = {}
    for ch in summary.channels.values():
        col = ch.topic.rsplit("/", 1)[-1]
        props = schemas[ch.schema_id]["properties"]
        if ch.topic.startswith("/simulated/latex/") and "value" in props:
            seen[col] = props["value"]["description"]
            assert props["value"]["description"] == f"[{unit_of_column(col)}]", ch.topic
    assert seen["flow_mid_m3_s"] == "[m^3/s]" and seen["vz_axis_mid_m_s"] == "[m/s]"
    assert seen["pressure_mid_pa"] == "[Pa]" and seen["diameter_mid_m"] == "[m]"
    reader = RrdReader(folder / "recording.rrd")
    names = set()
    for ch in reader.store(store=reader.blueprints()[0]).stream():
        rb = ch.to_record_batch()
        for n in rb.schema.names:
            if "name" in n.lower():
                names.update(v[0] if isinstance(v, list) else str(v) for v in rb.column(n).to_pylist() if v)
    # the viewer in a reader's units; the MCAP above keeps SI
    titles = ("pressure − reference_pressure_pa [mmHg]", "flow [ml/s]", "axial velocity [m/s]", "diameter [mm]")
    for title in (*titles, "displacement [mm]"):
        assert title in names, (title, sorted(names))


def test_the_notice_detector_sees_the_viewers_toasts(tmp_path):
    """A picture with the toast grey over its top-right corner counts as covered, one without
    it does not (the screenshot waits for the first)."""
    import matplotlib.image as mpimg

    from pipeline.screenshot import MAX_NOTICE, NOTICE_RGB, notice_fraction

    img = np.full((1080, 1920, 3), 13, dtype=np.uint8)
    mpimg.imsave(tmp_path / "clear.png", img)
    img[60:300, 1620:1910] = NOTICE_RGB
    mpimg.imsave(tmp_path / "toasts.png", img)
    assert notice_fraction(tmp_path / "clear.png") == 0.0
    assert notice_fraction(tmp_path / "toasts.png") > MAX_NOTICE
