"""The networks of a run in its recordings (issue 19), called from the two writers.

For every simulation of the run that is a network (``summary.json`` has a ``network``
section, :func:`pipeline.network_layout.load_network`):

* Rerun: ``/network/<label>/<quantity>`` (quantity ``pressure`` [mmHg] or ``flow`` [ml/s]): the
  tree drawn from its topology (:func:`pipeline.network_layout.tree_layout`), each vessel a line
  of three pieces (inlet, mid, outlet probes) as wide as the vessel's radius, coloured by the
  quantity at the current time of the ``time`` and ``cycle`` timelines on one scale over the
  judged cycle (viridis), the scale drawn beside it with its ticks; grey connectors from a
  parent's end to its children. ``/vessels/<name>/<quantity>/<label>/<site>``: the vessel's
  series at inlet, mid and outlet in the units of the other time series (:data:`DISPLAY`:
  pressure [mmHg], flow [ml/s], displacement η [mm]; the MCAP keeps SI).
* MCAP: ``/vessels/<name>/<label>/<column>`` for the same series (the columns
  ``{pressure,flow,eta}_{inlet,mid,outlet}_*`` of the vessel's probes table) and a leaf's
  Windkessel pressure, and a metadata record ``network/<label>`` (each vessel's parent and
  length). The vessels' whole tables stay in the run folder (``vessels/<name>/``); the
  recordings' single-vessel views (profiles, loops, fields) show the vessels the metrics
  judge and the root (:func:`pipeline.runfolder.load_run`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from ..display import simplest_first
from ..network_layout import SITES, NetworkRun, VesselSeries, load_networks
from .content import DISPLAY, RunContent

__all__ = [
    "networks_of",
    "colour_scale",
    "log_networks_rrd",
    "network_views",
    "write_networks_mcap",
    "vessel_columns",
    "QUANTITIES",
]

#: the quantities the tree is coloured by: (probe quantity, display factor, display unit)
QUANTITIES = {q: (q, DISPLAY[q][1], DISPLAY[q][0]) for q in ("pressure", "flow")}
#: the per-vessel series: (quantity in the path, probe quantity)
SERIES = (("pressure", "pressure"), ("flow", "flow"), ("displacement", "eta"))
#: a leaf's Windkessel capacitor pressure in its probes (the column the model writes)
WINDKESSEL_COLUMN = "windkessel_pressure_pa"
CONNECTOR = (110, 110, 110)
TEXT = (200, 200, 200)


def networks_of(content: RunContent) -> dict[str, NetworkRun]:
    """The network simulations of a run by label, simplest model first
    (:func:`pipeline.display.simplest_first`: the views of the first two show the zeroth
    order); none for a run of single vessels."""
    nets = load_networks(content.folder, content.simulations)
    return {k: nets[k] for k in simplest_first(nets, content.metrics.get("configurations") or {})}


@functools.cache
def _viridis() -> np.ndarray:
    """matplotlib's viridis as RGB (uint8, (256, 3)): its colours, rounded."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return (255 * cmap(np.arange(cmap.N))[:, :3] + 0.5).astype(np.uint8)


def colour_scale(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """RGB (uint8, ``(..., 3)``) of ``values`` on viridis over [lo, hi] (clipped; NaN black):
    the colour of the 256 that matplotlib's colormap picks for each value, taken from a table
    (the colormap itself works in floats, RGBA, about five times as long)."""
    lut = _viridis()
    span = hi - lo if hi > lo else 1.0
    u = np.clip((np.asarray(values, float) - lo) / span, 0.0, 1.0)
    bad = np.isnan(u)
    # as the colormap: the value's bin of 256, the top one holding 1.0 too
    index = np.minimum((np.where(bad, 0.0, u) * len(lut)).astype(np.intp), len(lut) - 1)
    rgb = lut[index]
    rgb[bad] = 0
    return rgb


def _pieces(net: NetworkRun) -> tuple[list[np.ndarray], list[float], list[str]]:
    """Three pieces per vessel (inlet, mid, outlet thirds), their widths and labels."""
    seg = net.layout()
    longest = max(b.end[0] for b in seg.values())
    row = min((b.start[1] for b in seg.values() if b.start[1] > 0), default=longest)
    r_max = max((v.radius_m for v in net.vessels.values() if np.isfinite(v.radius_m)), default=1.0)
    strips, widths, labels = [], [], []
    for name, s in seg.items():
        (x0, y), (x1, _) = s.start, s.end
        r = net.vessels[name].radius_m
        # as wide as the vessel's radius, the widest a fifth of a row (a line's radius here)
        w = 0.1 * min(row, 0.2 * longest) * (r / r_max if np.isfinite(r) else 0.5)
        for k, site in enumerate(SITES):
            a, b = x0 + (x1 - x0) * k / 3, x0 + (x1 - x0) * (k + 1) / 3
            strips.append(np.array([[a, y], [b, y]]))
            widths.append(w)
            labels.append(f"{name} ({site})")
    return strips, widths, labels


def _range(net: NetworkRun, quantity: str, judged: np.ndarray) -> tuple[float, float]:
    vals = np.concatenate([v.site(quantity, s)[judged] for v in net.vessels.values() for s in SITES])
    return float(vals.min()), float(vals.max())


def _judged(content: RunContent, net: NetworkRun) -> np.ndarray:
    """The judged part: the last cycle, or all of a transient experiment."""
    return np.ones(net.time_s.size, dtype=bool) if content.metrics.get("transient") else net.last_cycle()


def log_networks_rrd(rec, content: RunContent, networks: dict[str, NetworkRun], series: Callable[..., None]) -> None:
    """Log every network of the run to the Rerun stream ``rec``; ``series(rec, content, net,
    entity, t, values)`` is the writer's own temporal series on both timelines, so the vessels'
    series align with the rest of the recording."""
    import rerun as rr

    for label, net in networks.items():
        for name, v in net.vessels.items():
            for qty, probe in SERIES:
                for site in SITES:
                    col = f"{probe}_{site}"
                    if not any(c.startswith(col + "_") for c in v.probes):
                        continue
                    ent = f"/vessels/{name}/{qty}/{label}/{site}"
                    rec.log(ent, rr.SeriesLines(names=[f"{label}: {name} {site}"], widths=[1.5]), static=True)
                    series(rec, content, net, ent, net.time_s, v.site(probe, site) * DISPLAY[qty][1])
        strips, widths, labels = _pieces(net)
        seg = net.layout()
        connectors = [np.array(s.connector) for s in seg.values() if s.connector is not None]
        sel = _judged(content, net)
        times = net.time_s[sel]
        for view, (probe, factor, unit) in QUANTITIES.items():
            base = f"/network/{label}/{view}"
            rec.log(
                base + "/vessels", rr.LineStrips2D(strips, radii=widths, labels=labels, show_labels=False), static=True
            )
            if connectors:
                rec.log(base + "/connectors", rr.LineStrips2D(connectors, colors=[CONNECTOR], radii=[0.0]), static=True)
            names = list(seg)
            rec.log(
                base + "/names",
                rr.Points2D(
                    [seg[n].start for n in names],
                    labels=names,
                    radii=[0.0],
                    colors=[TEXT],
                    show_labels=len(names) <= 8,  # ADAN56's 77 names would hide the tree; hover shows them
                ),
                static=True,
            )
            lo, hi = _range(net, probe, sel)
            values = np.stack([net.vessels[n].site(probe, s)[sel] for n in seg for s in SITES], axis=1)
            colours = colour_scale(values, lo, hi)  # (n_t, n_pieces, 3)
            n_t, n_p = values.shape
            for idx in (
                [rr.TimeColumn("time", duration=times)],
                [rr.TimeColumn("cycle", duration=times - times[0])],
            ):
                rec.send_columns(
                    base + "/vessels",
                    indexes=idx,
                    columns=rr.LineStrips2D.columns(colors=colours.reshape(n_t * n_p, 3)).partition(np.full(n_t, n_p)),
                )
            _colour_bar(rec, base + "/scale", seg, lo * factor, hi * factor, f"{view} [{unit}]")


def _bar_place(seg: dict) -> tuple[float, float, float, float, float]:
    """Where the colour scale stands right of the tree: its x, width, top, height and the
    tree's right end (x_max) in the layout's units (y grows downwards, the root at the top)."""
    x_max = max(s.end[0] for s in seg.values())
    ys = [s.start[1] for s in seg.values()]
    top, height = min(ys), (max(ys) - min(ys)) or 0.3 * x_max
    return 1.15 * x_max, 0.04 * x_max, top, height, x_max


def _view_bounds(seg: dict) -> tuple[list[float], list[float]]:
    """The x and y ranges a network view opens on: the tree, the names left of its vessels,
    the colour scale with its tick labels and the title above it. Given in the blueprint, so
    that every view opens alike (fitted to its contents, a narrow view cut the scale's
    labels off in one view and not in the next)."""
    x, w, top, height, x_max = _bar_place(seg)
    ys = [y for s in seg.values() for y in (s.start[1], s.end[1])]
    return [-0.25 * x_max, x + 1.5 * w + 0.3 * x_max], [min(top - 0.25 * height, min(ys)), max(ys) + 0.12 * height]


def _colour_bar(rec, path: str, seg: dict, lo: float, hi: float, title: str) -> None:
    """The colour scale: a column of boxes right of the tree (low at the bottom), its ticks and
    title, in display units."""
    import rerun as rr
    from matplotlib.ticker import MaxNLocator

    x, w, top, height, _ = _bar_place(seg)
    n = 24
    edges = top + height - np.arange(n + 1) * height / n  # from the bottom (lo) up
    rec.log(
        path + "/bar",
        rr.LineStrips2D(
            [np.array([[x, edges[k]], [x, edges[k + 1]]]) for k in range(n)],
            radii=[0.5 * w],
            colors=colour_scale(np.arange(n) / (n - 1), 0.0, 1.0),
        ),
        static=True,
    )
    span = hi - lo if hi > lo else 1.0
    ticks = [
        t
        for t in MaxNLocator(5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
        if lo - 1e-9 * span <= t <= hi + 1e-9 * span
    ] or [lo]
    pos = [[x + 1.5 * w, top + height * (1 - (t - lo) / span)] for t in ticks] + [[x, top - 0.12 * height]]
    rec.log(
        path + "/ticks",
        rr.Points2D(pos, labels=[f"{t:g}" for t in ticks] + [title], radii=[0.0], colors=[TEXT], show_labels=True),
        static=True,
    )


def network_views(networks: dict[str, NetworkRun]) -> list:
    """The blueprint's views of the networks: the tree coloured by pressure and by flow (the
    first two networks), the root's pressure and flow and the last leaf's pressure at inlet, mid
    and outlet (every vessel's series are under /vessels)."""
    import rerun.blueprint as rrb

    views: list = []
    for label in list(networks)[:2]:
        x_range, y_range = _view_bounds(networks[label].layout())
        for view in QUANTITIES:
            views.append(
                rrb.Spatial2DView(
                    origin=f"/network/{label}/{view}",
                    name=f"network {label}: {view}",
                    visual_bounds=rrb.VisualBounds2D(x_range=x_range, y_range=y_range),
                )
            )
    if networks:
        net = next(iter(networks.values()))
        root = next(n for n, v in net.vessels.items() if v.parent is None)
        parents = {v.parent for v in net.vessels.values()}
        leaf = next(n for n in reversed(net.vessels) if n not in parents)
        for name, (qty, probe) in ((root, SERIES[0]), (root, SERIES[1]), (leaf, SERIES[0])):
            unit, factor = DISPLAY[qty]
            vals = np.concatenate([net.vessels[name].site(probe, s) for s in SITES]) * factor
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.05 * (hi - lo) if hi > lo else 0.05 * max(abs(hi), 1e-300)
            views.append(
                rrb.TimeSeriesView(
                    origin=f"/vessels/{name}/{qty}",
                    name=f"{name}: {qty} [{unit}] (every vessel under /vessels)",
                    # given, so the view opens fitted (as the writer's own series views)
                    axis_y=rrb.ScalarAxis(range=(lo - pad, hi + pad)),
                )
            )
    return views


def vessel_columns(v: VesselSeries) -> list[str]:
    """The probe columns a vessel's series are recorded from: pressure, flow and η at its
    inlet, mid and outlet, and the Windkessel pressure of a leaf that has one."""
    units = {"pressure": "pa", "flow": "m3_s", "eta": "m"}
    cols = [f"{probe}_{site}_{units[probe]}" for _, probe in SERIES for site in SITES]
    return [c for c in cols + [WINDKESSEL_COLUMN] if c in v.probes]


def write_networks_mcap(
    networks: dict[str, NetworkRun],
    scalar_channel: Callable[[str, str, np.ndarray, np.ndarray, dict], None],
    add_metadata: Callable[[str, dict], None],
) -> None:
    """The MCAP channels of every network: ``scalar_channel(topic, column, t, values, meta)``
    writes one channel (the writer's own schema and message form)."""
    import json

    for label, net in networks.items():
        for name, v in net.vessels.items():
            for col in vessel_columns(v):
                scalar_channel(
                    f"/vessels/{name}/{label}/{col}",
                    col,
                    net.time_s,
                    v.probes[col],
                    {"kind": "simulated", "vessel": name},
                )
        add_metadata(
            f"network/{label}",
            {
                n: json.dumps({"parent": v.parent, "length_m": v.length_m, "radius_m": v.radius_m})
                for n, v in net.vessels.items()
            },
        )
