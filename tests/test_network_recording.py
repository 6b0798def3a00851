"""The network in the recordings: a finished run folder given a synthetic network (the output
layout of issue 19: summary.json's network section and vessels/<name>/probes.parquet; the series
are an analytic travelling wave written for this test, not a simulation) is recorded with the
tree coloured by the vessels' values on the stated scale, the per-vessel series under
/vessels/<name>/... in the rrd and as /vessels/<name>/... topics in the MCAP."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from rerun.chunk import RrdReader

from pipeline.network_layout import SITES, load_network
from pipeline.recording import record_run
from pipeline.recording.content import DISPLAY
from pipeline.recording.network_view import colour_scale
from pipeline.tables import read_table, write_table
from pipeline.units import MMHG_PA

VESSELS = [("aorta", None, 0.086, 0.0086), ("iliac_1", "aorta", 0.085, 0.006), ("iliac_2", "aorta", 0.085, 0.006)]
#: the finished run the synthetic network is added to: the smallest shipped one (one
#: simulation, labelled so), whose recordings are quick to write and to read back
HOST, LABEL = "armentano-human-femoral", "femoral"


def synthetic_network(sim_folder, period_s: float) -> dict[str, pd.DataFrame]:
    """Add a three-vessel network to a finished simulation folder: P = 10 kPa + 2 kPa sin(ω t −
    φ), Q = 10 ml/s (1 + sin(ω t − φ)), η = 0.1 mm sin(ω t − φ), φ growing along the tree."""
    t = read_table(sim_folder / "probes.parquet")["time_s"]
    w = 2 * np.pi / period_s
    summary = json.loads((sim_folder / "summary.json").read_text())
    summary["network"] = {"vessels": [{"name": n, "parent": p, "length_m": L, "radius_m": r} for n, p, L, r in VESSELS]}
    (sim_folder / "summary.json").write_text(json.dumps(summary))
    out = {}
    for i, (name, _, _, _) in enumerate(VESSELS):
        cols = {"time_s": t}
        for k, site in enumerate(SITES):
            phi = 0.3 * (i + k)
            cols[f"pressure_{site}_pa"] = 1e4 + 2e3 * np.sin(w * t - phi)
            cols[f"flow_{site}_m3_s"] = 1e-5 * (1 + np.sin(w * t - phi)) / (1 + (i > 0))
            cols[f"eta_{site}_m"] = 1e-4 * np.sin(w * t - phi)
        frame = pd.DataFrame(cols)
        (sim_folder / "vessels" / name).mkdir(parents=True)
        write_table(sim_folder / "vessels" / name / "probes.parquet", {c: frame[c].to_numpy() for c in frame})
        out[name] = frame
    return out


@pytest.fixture(scope="module")
def network_run(main_job, tmp_path_factory):
    folder = tmp_path_factory.mktemp("netrec") / HOST
    shutil.copytree(main_job / HOST, folder, ignore=shutil.ignore_patterns("*.rrd", "*.mcap"))
    period = json.loads((folder / LABEL / "summary.json").read_text())["periodicity"]["period_s"]
    frames = synthetic_network(folder / LABEL, period)
    record_run(folder)
    return folder, frames


def _chunks(path, entity):
    return [ch.to_record_batch() for ch in RrdReader(path).store().stream() if ch.entity_path == entity]


def test_vessel_series_in_the_rrd(network_run):
    folder, frames = network_run
    for name, frame in frames.items():
        for qty, col in (
            ("pressure", "pressure_mid_pa"),
            ("flow", "flow_outlet_m3_s"),
            ("displacement", "eta_inlet_m"),
        ):
            site = col.split("_")[1]
            batches = [
                b
                for b in _chunks(folder / "recording.rrd", f"/vessels/{name}/{qty}/{LABEL}/{site}")
                if "time" in b.schema.names
            ]
            t = np.concatenate([np.array([x.value for x in b.column("time").to_pandas()]) / 1e9 for b in batches])
            v = np.concatenate([np.array([r[0] for r in b.column("Scalars:scalars").to_pylist()]) for b in batches])
            order = np.argsort(t, kind="stable")
            assert np.allclose(t[order], frame["time_s"], rtol=0, atol=2e-9)
            # in the units of the other time series (mmHg, ml/s, mm); the MCAP keeps SI
            assert np.allclose(v[order], frame[col].to_numpy() * DISPLAY[qty][1], rtol=1e-15, atol=0)


def test_tree_coloured_on_the_scale(network_run):
    folder, frames = network_run
    net = load_network(folder / LABEL, LABEL)
    sel = net.last_cycle()
    ent = f"/network/{LABEL}/pressure/vessels"
    batches = _chunks(folder / "recording.rrd", ent)
    static = [b for b in batches if "LineStrips2D:strips" in b.schema.names]
    assert len(static[0].column("LineStrips2D:strips").to_pylist()[0]) == 3 * len(VESSELS)
    timed = [b for b in batches if "cycle" in b.schema.names and "LineStrips2D:colors" in b.schema.names]
    colours = [row for b in timed for row in b.column("LineStrips2D:colors").to_pylist()]
    assert len(colours) == int(sel.sum())
    values = np.stack([frames[n][f"pressure_{s}_pa"].to_numpy()[sel] for n, *_ in VESSELS for s in SITES], axis=1)
    lo, hi = values.min(), values.max()
    j = int(np.argmax(values[:, 0]))  # the frame of the aorta inlet's peak: its piece is the top of the scale
    rgb = colour_scale(values[j], lo, hi)
    packed = [(int(r) << 24) | (int(g) << 16) | (int(b) << 8) | 255 for r, g, b in rgb]
    assert colours[j] == packed
    assert packed[0] == ((253 << 24) | (231 << 16) | (37 << 8) | 255)  # viridis(1), the scale's top
    ticks = _chunks(folder / "recording.rrd", f"/network/{LABEL}/pressure/scale/ticks")
    labels = [x for b in ticks for x in b.column("Points2D:labels").to_pylist()[0]]
    ticks_mmhg = [float(x) for x in labels[:-1]]  # the scale in mmHg, as every other view
    assert "pressure [mmHg]" in labels and len(ticks_mmhg) >= 3
    assert all(lo / MMHG_PA - 1e-9 <= x <= hi / MMHG_PA + 1e-9 for x in ticks_mmhg), (ticks_mmhg, lo, hi)


def test_each_network_view_opens_on_the_whole_tree_and_its_scale(network_run):
    """The blueprint gives each tree view its bounds, around every vessel, the colour scale and
    its tick labels and title (fitted to its contents, one narrow view of the bifurcation cut
    the scale off where the next did not)."""
    from pipeline.recording.network_view import network_views

    folder, _ = network_run
    net = load_network(folder / LABEL, LABEL)
    views = [v for v in network_views({LABEL: net}) if v.origin.startswith("/network/")]
    assert len(views) == 2  # pressure and flow
    for view in views:
        bounds = view.properties["VisualBounds2D"].range.as_arrow_array().to_pylist()[0]
        (x0, x1), (y0, y1) = bounds["x_range"], bounds["y_range"]
        points = []
        for sub, column in (("vessels", "LineStrips2D:strips"), ("scale/bar", "LineStrips2D:strips")):
            for b in _chunks(folder / "recording.rrd", f"{view.origin}/{sub}"):
                if column in b.schema.names:
                    points += [p for strip in b.column(column).to_pylist()[0] for p in strip]
        for b in _chunks(folder / "recording.rrd", f"{view.origin}/scale/ticks"):
            points += b.column("Points2D:positions").to_pylist()[0]
        xy = np.array(points, dtype=float)
        assert len(xy) > 3 * len(VESSELS)
        assert x0 < xy[:, 0].min() and xy[:, 0].max() < x1 and y0 < xy[:, 1].min() and xy[:, 1].max() < y1


def test_vessel_topics_in_the_mcap(network_run):
    folder, frames = network_run
    counts: dict[str, int] = {}
    values: dict[str, list] = {}
    with open(folder / "recording.mcap", "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        vessels = [c.topic for c in reader.get_summary().channels.values() if c.topic.startswith("/vessels/")]
        for _, channel, message in reader.iter_messages(topics=vessels):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            values.setdefault(channel.topic, []).append(json.loads(message.data)["value"])
    for name, frame in frames.items():
        for col in frame.columns[1:]:
            topic = f"/vessels/{name}/{LABEL}/{col}"
            assert counts[topic] == len(frame)
            assert values[topic] == frame[col].tolist()
    assert json.loads(meta[f"network/{LABEL}"]["iliac_2"])["parent"] == "aorta"


def test_a_network_is_recorded_in_proportion(main_job):
    """ADAN56's run: the single-vessel views (probes, profiles, loops, fields) for the vessels
    its metrics judge and the root only, every vessel's sites under /vessels/ (its whole
    tables stay in the run folder); `pipeline check` reads every vessel."""
    from pipeline.recording import load_run

    folder = main_job / "adan56-openbf"
    assert set(load_run(folder).simulations) == {"zeroth/aortic_arch_i"}
    every = load_run(folder, every_vessel=True).simulations
    assert len(every) == 77
    bifurcation = load_run(main_job / "boileau-aortic-bifurcation").simulations
    assert {label.split("/")[1] for label in bifurcation} == {"aorta", "iliac_1"}  # iliac_2 is judged nowhere
    with open(folder / "recording.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    simulated = {t.split("/")[3] for t in topics if t.startswith("/simulated/zeroth/")}
    assert simulated == {"aortic_arch_i"}
    for label in every:
        name = label.split("/")[1]
        sites = {t.rsplit("/", 1)[1] for t in topics if t.startswith(f"/vessels/{name}/zeroth/")}
        assert {f"{q}_{s}_{u}" for q, u in (("pressure", "pa"), ("flow", "m3_s"), ("eta", "m")) for s in SITES} <= sites


def test_the_benchmark_figure_has_a_row_per_judged_site(main_job):
    """The bifurcation's figure: the aorta's midpoint, the junction (the aorta's outlet) and an
    iliac's midpoint, each row the simulated site beside the 3D solution placed there."""
    from pipeline.recording import load_run
    from pipeline.report.plots import _benchmark_rows

    content = load_run(main_job / "boileau-aortic-bifurcation")
    rows = _benchmark_rows(content)
    assert [title for title, _, _ in rows] == ["aorta", "aorta@outlet", "iliac_1"]
    for title, members, placed in rows:
        vessel, _, site = title.partition("@")
        assert (f"zeroth/{vessel}", site or "mid") in members  # and every correction set's run there
        assert {label.split("/")[1] for label, _ in members} == {vessel}
        assert placed.split("/", 1)[1] == title
        models = {ms.model for ms in content.measured if ms.simulation == placed and ms.group == "reference"}
        assert any(m and m.startswith("3D fluid-structure") for m in models), (placed, models)
