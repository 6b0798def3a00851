"""The Rerun recording (``recording.rrd``) of a run, with its default blueprint.

Two timelines: ``time`` (the whole run, a duration in seconds) and ``cycle`` (the judged
part only — the last cycle, or the whole run of a transient experiment — from 0), which the
blueprint opens on, so that a reviewer starts where the comparison is made. Layout of entity
paths:

Time series are shown in the units a reader uses (:data:`DISPLAY`: mmHg, mm, ml/s; the view
titles name them; the MCAP file keeps SI):

* ``/<quantity>/simulated/<label>/<probe>``  whole probe series (``send_columns``), lines; the
  probes of one simulation in shades of its colour, named "<label>: inlet" etc.;
* ``/<quantity>/measured/<name>``            dataset series and reported values, points;
* ``/<quantity>/reference/<name>``           results of another model (a benchmark's 3D
  solution, a 1D scheme) placed as compared beside a simulation's last cycle, lines;
* ``/judged_bars``  every judged metric's score over its threshold, a bar each on a log scale
  (green passes, red fails, orange fails as a declared known gap), named beside it;
* ``/judged/<metric>/{simulated,reference}`` every other judged number with a reference, over
  its reference (a reported modulus, a lag, a calibrated E): the reference at 1, a threshold
  band where the comparison is relative;
* ``/profiles/vz/<label>``, ``/profiles/vr_mm_s/<label>``  mid-tube profiles over time on
  labelled axes (velocity across, r up), and reported maxima as lines;
* ``/loops/pressure_diameter/<label>``      last-cycle loop and its moving point on axes in
  mm and kPa, one scale for all simulations so their sizes compare;
  ``/loops/stress_strain/<label>`` with τ, e of (8.1);
* ``/fields/<label>/eta_zt``, ``/fields/<label>/vz_rt``  space–time fields as tensors, with
  their value range (values on hover);
* ``/field_maps/<label>/eta_zt``, ``/field_maps/<label>/vz_rt``  the same over the judged
  part as pictures with axes in s and mm and a colour scale (:mod:`.field_maps`), for the
  first two simulations;
* ``/metrics``, ``/provenance``              markdown documents (the metrics with the run's
  warnings).
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..display import judged_ratio, judges_any, simplest_first, verdict_colour
from ..metrics import stress_strain_8_1
from ..units import unit_of_column
from .content import DISPLAY, PROBES_RECORDED, RunContent, SimulatedRun
from .field_maps import FIELD_MAPS, field_map
from .network_view import log_networks_rrd, network_views, networks_of
from .text import metrics_markdown, provenance_markdown

__all__ = ["write_rrd", "blueprint", "PALETTE"]

#: colours of the simulations in their order; measured data is always red
PALETTE = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14))
MEASURED = (214, 39, 40)
#: colours of the results of other models (a benchmark's references) on the viewer's dark
#: background: white, then greys
REFERENCE = ((240, 240, 240), (150, 150, 150), (200, 170, 120))
QUANTITIES = ("pressure", "pressure_drop", "diameter", "displacement", "flow", "axial_velocity")
UNITS = {q: unit_of_column(next(c for c, g in PROBES_RECORDED if g == q)) for q in QUANTITIES}
#: the quantity of a data column that no probe has, by its SI unit
BY_UNIT = {"Pa": "pressure", "m^3/s": "flow", "m/s": "axial_velocity"}


def quantity_of(column: str) -> str:
    """The view a column is drawn in: its probe's, else the one of its unit (a diameter or
    a displacement by its name); "other" when none fits."""
    known = dict(PROBES_RECORDED)
    if column in known:
        return known[column]
    unit = unit_of_column(column)
    if unit == "m":
        return "diameter" if "diameter" in column else "displacement"
    return BY_UNIT.get(unit, "other")


def _scale(quantity: str) -> float:
    return DISPLAY.get(quantity, ("", 1.0))[1]


#: view titles that say more than the quantity: the simulation's pressures are relative to
#: its reference_pressure_pa (data on another datum are placed on it when written)
VIEW_NAMES = {"pressure": "pressure − reference_pressure_pa", "pressure_drop": "pressure drop P(0) − P(L)"}
#: how a probe is named in a legend, and its shade of the simulation's colour (0 dark .. 1 light)
PROBE_NAMES = {
    "pressure_inlet_pa": ("inlet", 0.0),
    "pressure_mid_pa": ("mid-tube", 0.5),
    "pressure_outlet_pa": ("outlet", 1.0),
    "pressure_drop_pa": ("P(0) − P(L)", 0.5),
    "diameter_mid_m": ("mid-tube", 0.5),
    "eta_mid_m": ("mid-tube", 0.5),
    "flow_inlet_m3_s": ("inlet", 0.0),
    "flow_mid_m3_s": ("mid-tube", 0.5),
    "flow_outlet_m3_s": ("outlet", 1.0),
    "vz_axis_mid_m_s": ("axis, mid-tube", 0.5),
}
AXES = (200, 200, 200)


def _shade(color, t: float) -> tuple[int, int, int]:
    """A shade of ``color``: t = 0 darker, 0.5 itself, 1 lighter."""
    c = np.array(color, dtype=float)
    out = c * (0.55 + 0.9 * t) if t < 0.5 else c + (255 - c) * (t - 0.5) * 1.1
    return tuple(int(v) for v in np.clip(out, 0, 255))  # type: ignore[return-value]


def _nice_ticks(lo: float, hi: float, n: int = 4) -> np.ndarray:
    """Round tick values inside [lo, hi] (about n of them)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.array([lo])
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)
    first = math.ceil(lo / step) * step
    return np.arange(first, hi + 1e-9 * step, step)


class _Frame:
    """A 2D view's mapping from physical values (display units) to a box of about unit size,
    with the axes drawn as labelled ticks — spatial views have no axes of their own."""

    def __init__(
        self,
        x_lo,
        x_hi,
        y_lo,
        y_hi,
        x_title: str,
        y_title: str,
        x_zero: bool = False,
        y_ticks: bool = True,
        aspect: float = 1.0,
    ) -> None:
        pad_x = 0.04 * (x_hi - x_lo or 1.0)
        pad_y = 0.04 * (y_hi - y_lo or 1.0)
        self.x0, self.x1 = x_lo - pad_x, x_hi + pad_x
        self.y0, self.y1 = y_lo - pad_y, y_hi + pad_y
        self.x_title, self.y_title, self.x_zero, self.y_ticks = x_title, y_title, x_zero, y_ticks
        self.aspect = aspect  # the box's width over its height (2D views keep their aspect)

    def map(self, x, y) -> np.ndarray:
        """Points in the view (y up: 2D views draw y downwards)."""
        u = self.aspect * (np.asarray(x, float) - self.x0) / (self.x1 - self.x0)
        v = (np.asarray(y, float) - self.y0) / (self.y1 - self.y0)
        return np.stack([u, -v], axis=-1)

    def bounds(self) -> rrb.VisualBounds2D:
        return rrb.VisualBounds2D(x_range=[-0.18, 1.05], y_range=[-1.08, 0.2])

    def log(self, rec: rr.RecordingStream, path: str) -> None:
        corner = self.map([self.x0, self.x0, self.x1], [self.y1, self.y0, self.y0])
        strips = [corner]
        xt = _nice_ticks(self.x0, self.x1)
        yt = _nice_ticks(self.y0, self.y1) if self.y_ticks else np.array([])
        tick = 0.015
        for x in xt:
            p = self.map([x, x], [self.y0, self.y0])[:, :]
            p[1, 1] += tick
            strips.append(p)
        for y in yt:
            p = self.map([self.x0, self.x0], [y, y])
            p[1, 0] -= tick
            strips.append(p)
        if self.x_zero and self.x0 < 0 < self.x1:
            strips.append(self.map([0.0, 0.0], [self.y0, self.y1]))
        rec.log(path + "/lines", rr.LineStrips2D(strips, colors=[AXES], radii=[0.0015]), static=True)
        pts = [self.map(x, self.y0) + [0.0, 0.05] for x in xt] + [self.map(self.x0, y) - [0.09, 0.0] for y in yt]
        labels = [f"{x:g}" for x in xt] + [f"{y:g}" for y in yt]
        pts += [self.map(0.5 * (self.x0 + self.x1), self.y0) + [0.0, 0.12], self.map(self.x0, self.y1) + [0.0, -0.08]]
        labels += [self.x_title, self.y_title]
        rec.log(
            path + "/labels",
            rr.Points2D(np.array(pts), labels=labels, colors=[AXES], radii=[0.001], show_labels=True),
            static=True,
        )


def _judged_mask(content: RunContent, sim: SimulatedRun) -> np.ndarray:
    if content.metrics.get("transient"):
        return np.ones(sim.time_s.size, dtype=bool)
    return sim.last_cycle()


def _cycle_index(content: RunContent, sim: SimulatedRun, t: np.ndarray) -> list:
    """The ``cycle`` timeline of times ``t`` of the judged part (from 0)."""
    start = sim.time_s[_judged_mask(content, sim)][0]
    return [rr.TimeColumn("cycle", duration=np.asarray(t) - start)]


def _series(
    rec: rr.RecordingStream, content: RunContent, sim: SimulatedRun, ent: str, t, values, indexes: dict | None = None
) -> None:
    """A temporal series on both timelines (the ``cycle`` one holds the judged part).

    ``indexes`` keeps the time columns of each time array given (by identity) for the next
    series on the same times: a run's probes, and a network's hundreds of vessel series,
    share one time array, whose columns are then built once."""
    key = (id(sim), id(t))
    held = indexes.get(key) if indexes is not None else None
    if held is None or held[0] is not sim or held[1] is not t:
        times = np.asarray(t, float)
        sel = _judged_mask(content, sim)
        lo, hi = sim.time_s[sel][0], sim.time_s[sel][-1]
        keep = (times >= lo - 1e-12) & (times <= hi + 1e-12)
        cycle = _cycle_index(content, sim, times[keep]) if keep.any() else None
        held = (sim, t, [rr.TimeColumn("time", duration=times)], keep, cycle)
        if indexes is not None:
            indexes[key] = held  # holding sim and t, so that their ids are not reused meanwhile
    _, _, whole, keep, cycle = held
    rec.send_columns(ent, indexes=whole, columns=rr.Scalars.columns(scalars=values))
    if cycle is not None:
        rec.send_columns(ent, indexes=cycle, columns=rr.Scalars.columns(scalars=np.asarray(values, float)[keep]))


def _loops(content: RunContent, rec: rr.RecordingStream) -> None:
    """The pressure–diameter and stress–strain loops of the judged part on shared axes."""
    sims = [(k, content.simulations[k]) for k in _in_full(content)]
    data = {}
    for label, sim in sims:
        sel = _judged_mask(content, sim)
        d, p = sim.probes["diameter_mid_m"], sim.probes["pressure_mid_pa"]
        tau, strain = stress_strain_8_1(p, sim.probes["eta_mid_m"], sim.radius_m, sim.thickness_m)
        data[label] = {
            "pressure_diameter": (1e3 * d[sel], 1e-3 * p[sel]),
            "stress_strain": (strain[sel], 1e-3 * tau[sel]),
        }
    titles = {
        "pressure_diameter": ("diameter [mm]", "pressure − p_ref [kPa]"),
        "stress_strain": ("strain e = (R + η)/R (8.1) [-]", "stress τ (8.1) [kPa]"),
    }
    for view, (xt, yt) in titles.items():
        xs = np.concatenate([data[k][view][0] for k in data])
        ys = np.concatenate([data[k][view][1] for k in data])
        frame = _Frame(float(xs.min()), float(xs.max()), float(ys.min()), float(ys.max()), xt, yt)
        frame.log(rec, f"/loops/{view}/axes")
        for i, (label, sim) in enumerate(sims):
            color = PALETTE[i % len(PALETTE)]
            x, y = data[label][view]
            pts = frame.map(x, y)
            rec.log(
                f"/loops/{view}/{label}/curve",
                rr.LineStrips2D([np.vstack([pts, pts[:1]])], colors=[color], labels=[label], show_labels=False),
                static=True,
            )
            times = sim.time_s[_judged_mask(content, sim)]
            for idx in ([rr.TimeColumn("time", duration=times)], _cycle_index(content, sim, times)):
                rec.send_columns(
                    f"/loops/{view}/{label}/point",
                    indexes=idx,
                    columns=rr.Points2D.columns(
                        positions=pts, colors=np.tile(color, (len(pts), 1)), radii=np.full(len(pts), 0.012)
                    ),
                )


def _profiles(content: RunContent, rec: rr.RecordingStream) -> None:
    """v_z(r) and v_r(r) at mid-tube over time on labelled axes, with reported maxima."""
    sims = [(k, content.simulations[k]) for k in _in_full(content)]
    reported = {
        "vz": [
            m
            for m in content.metrics["metrics"]
            if m.get("extract") == "field_max" and m["args"].get("quantity") == "vz"
        ],
        "vr": [
            m
            for m in content.metrics["metrics"]
            if m.get("extract") == "field_max" and m["args"].get("quantity") == "vr"
        ],
    }
    for name, attr, scale, unit in (("vz", "vz_mid_m_s", 1.0, "m/s"), ("vr_mm_s", "vr_mid_m_s", 1e3, "mm/s")):
        key = "vz" if name == "vz" else "vr"
        refs = [m["reference"]["value"] * scale for m in reported[key] if m.get("reference")]
        vals = np.concatenate(
            [getattr(sim, attr)[_judged_mask(content, sim)].ravel() * scale for _, sim in sims] + [np.array(refs)]
        )
        r_max = max(float(sim.r_mid_m.max()) for _, sim in sims) * 1e3
        frame = _Frame(
            float(min(vals.min(), 0.0)),
            float(max(vals.max(), 0.0)),
            0.0,
            r_max,
            f"{key.replace('v', 'v_')} [{unit}]",
            "r [mm]",
            x_zero=True,
        )
        frame.log(rec, f"/profiles/{name}/axes")
        with_ref = [m for m in reported[key] if m.get("reference")]  # a field maximum may be informative only
        for m, v in zip(with_ref, refs, strict=True):
            ref = m["reference"]
            for sign in (1.0, -1.0) if key == "vr" else (1.0,):
                rec.log(
                    f"/profiles/{name}/reported/{m['id']}{'_neg' if sign < 0 else ''}",
                    rr.LineStrips2D(
                        [frame.map([sign * v, sign * v], [0.0, r_max])],
                        colors=[MEASURED],
                        radii=[0.003],
                        labels=[f"{m['id']}: {ref['kind']} max |{key}| = {ref['value'] * scale:g} {unit}"],
                        show_labels=sign > 0,
                    ),
                    static=True,
                )
        for i, (label, sim) in enumerate(sims):
            color = PALETTE[i % len(PALETTE)]
            arr = getattr(sim, attr) * scale
            strips = frame.map(arr, sim.r_mid_m * 1e3)
            n = sim.time_s.size
            sel = np.nonzero(_judged_mask(content, sim))[0]
            peak = int(sel[np.argmax(np.abs(sim.probes["flow_mid_m3_s"][sel]))])
            rec.log(
                f"/profiles/{name}/{label}_at_peak_flow",
                rr.LineStrips2D(
                    [strips[peak]],
                    colors=[_shade(color, 0.9)],
                    radii=[0.002],
                    labels=[f"{label} at peak flow, t = {sim.time_s[peak]:.3f} s"],
                    show_labels=False,
                ),
                static=True,
            )
            for idx, rows in (
                ([rr.TimeColumn("time", duration=sim.time_s)], np.arange(n)),
                (_cycle_index(content, sim, sim.time_s[sel]), sel),
            ):
                rec.send_columns(
                    f"/profiles/{name}/{label}",
                    indexes=idx,
                    columns=rr.LineStrips2D.columns(
                        strips=strips[rows],
                        colors=np.tile(color, (len(rows), 1)),
                    ).partition(np.ones(len(rows), dtype=int)),
                )


def _in_full(content: RunContent) -> list[str]:
    """The simulations drawn with profiles, loops and fields, simplest model first
    (:func:`pipeline.display.simplest_first`): all, but of a swept family (``name-0``,
    ``name-1``, … of three or more) only its first — a sweep's comparison is in its series and
    the report's figure, and forty profile strips would bury the view."""
    import re

    out = []
    # the simplest model first: the views that show only the first two show the zeroth order
    for label in simplest_first(content.simulations, content.metrics.get("configurations") or {}):
        m = re.fullmatch(r"(.+)-(\d+)", label)
        family = m is not None and sum(k.startswith(m.group(1) + "-") for k in content.simulations) >= 3
        if not family or m.group(2) == "0":  # type: ignore[union-attr]
            out.append(label)
    return out


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    return tuple(int(hex_colour[k : k + 2], 16) for k in (1, 3, 5))  # type: ignore[return-value]


#: the bars' view: the frame of unit size and room right of it for the metrics' names
BARS_BOUNDS = rrb.VisualBounds2D(x_range=[-0.12, 3.3], y_range=[-1.32, 0.12])


def _judged_bars(content: RunContent, rec: rr.RecordingStream) -> bool:
    """``/judged_bars``: every judged metric's distance from its threshold as a bar on a log
    scale (the report's error panel, :func:`pipeline.display.judged_ratio`): right of the line
    at 0 fails; green passes, red fails, orange fails as a declared known gap; each bar named
    with its metric and number. False when the experiment judges nothing."""
    rows = [(m, judged_ratio(m)) for m in content.metrics["metrics"]]
    judged = [(m, float(r)) for m, r in rows if r is not None]
    if not judged:
        return False
    x = np.log10(np.clip([r for _, r in judged], 1e-3, 1e3))
    lo, hi = min(-1.0, math.floor(x.min())), max(1.0, math.ceil(x.max()))
    n = len(judged)
    frame = _Frame(lo, hi, -0.6, n - 0.4, "log₁₀(score / threshold): ≤ 0 passes", "", y_ticks=False, aspect=2.2)
    frame.log(rec, "/judged_bars/axes")
    ys = np.arange(n)[::-1].astype(float)
    rec.log(
        "/judged_bars/bars",
        rr.LineStrips2D(
            [frame.map([0.0, xi if xi != 0 else 1e-3], [y, y]) for xi, y in zip(x, ys, strict=True)],
            colors=[_rgb(verdict_colour(m)) for m, _ in judged],
            radii=[0.3 / (frame.y1 - frame.y0)],
        ),
        static=True,
    )
    rec.log(
        "/judged_bars/threshold",
        rr.LineStrips2D([frame.map([0.0, 0.0], [frame.y0, frame.y1])], colors=[(240, 240, 240)], radii=[0.002]),
        static=True,
    )
    names = [
        f"{m['id']}: {r:.3g}" + (" (known gap)" if not m["passed"] and m.get("known_gap") else "") for m, r in judged
    ]
    at = np.array([frame.map(frame.x1, y) + [0.02 + 0.0045 * len(t), 0.0] for t, y in zip(names, ys, strict=True)])
    rec.log(
        "/judged_bars/names",
        # named beside each bar where they fit; of more, each name shows on hover
        rr.Points2D(
            at, labels=names, colors=[_rgb(verdict_colour(m)) for m, _ in judged], radii=[0.0], show_labels=n <= 10
        ),
        static=True,
    )
    return True


def _judged_numbers(content: RunContent, rec: rr.RecordingStream) -> None:
    rows = content.judged_rows()
    if not rows:
        return
    sim = next(iter(sorted(content.simulations.items())))[1]
    t = sim.time_s[_judged_mask(content, sim)][[0, -1]]
    for i, row in enumerate(rows):
        color = PALETTE[i % len(PALETTE)]
        base = f"/judged/{row['id']}"
        ratio = row["value"] / row["reference"]
        rec.log(
            base + "/simulated",
            rr.SeriesLines(
                colors=[color],
                widths=[2.5],
                names=[f"{row['id']}: simulated {row['value']:.4g} {row['unit']} (×{ratio:.3g})"],
            ),
            static=True,
        )
        _series(rec, content, sim, base + "/simulated", t, [ratio, ratio])
        rec.log(
            base + "/reference",
            rr.SeriesPoints(
                colors=[MEASURED],
                markers=["cross"],
                marker_sizes=[7.0],
                names=[f"{row['id']}: {row['kind']} {row['reference']:.4g} {row['unit']} ({row['source']})"],
            ),
            static=True,
        )
        _series(rec, content, sim, base + "/reference", t, [1.0, 1.0])
        if row["band"]:
            for edge, v in zip(("band_low", "band_high"), row["band"], strict=True):
                rec.log(
                    base + "/" + edge,
                    rr.SeriesLines(colors=[(240, 160, 160)], widths=[0.8], names=[f"{row['id']}: threshold"]),
                    static=True,
                )
                _series(rec, content, sim, base + "/" + edge, t, [v, v])


def write_rrd(content: RunContent, path, provenance_extra: dict | None = None, networks: dict | None = None) -> None:
    """Write ``path`` (the caller renames it into place); ``networks`` are the run's network
    simulations (:func:`.network_view.networks_of`, read here when not given).

    The recording is encoded in memory and written by this process, not by the SDK's file
    sink: that sink logs an OS failure (a full disk) instead of raising it, and can block on
    it, so a damaged file would look written. Here a failed write is an ``OSError``."""
    rec = rr.RecordingStream(
        application_id=f"arterial-fsi-{content.experiment}",
        recording_id=content.run_id,
        send_properties=False,  # a start time would make two recordings of one run differ
        # chunks only at the explicit flush, never on a timer: the chunking (and so the file)
        # must not depend on how busy the machine is while recording
        batcher_config=rr.ChunkBatcherConfig.NEVER(),
    )
    stream = rr.binary_stream(recording=rec)
    networks = networks_of(content) if networks is None else networks
    rec.send_blueprint(blueprint(content, networks), make_active=False, make_default=True)
    indexes: dict = {}  # the time columns of each time array (_series)
    drawn = _in_full(content)
    full, pictured = set(drawn), drawn[:2]  # pictured: the fields the blueprint shows as pictures
    for i, (label, sim) in enumerate(sorted(content.simulations.items())):
        color = PALETTE[i % len(PALETTE)]
        for col, qty in PROBES_RECORDED:
            ent = f"/{qty}/simulated/{label}/{col}"
            where, shade = PROBE_NAMES[col]
            rec.log(
                ent,
                rr.SeriesLines(colors=[_shade(color, shade)], names=[f"{label}: {where}"], widths=[1.5]),
                static=True,
            )
            _series(rec, content, sim, ent, sim.time_s, sim.probes[col] * _scale(qty), indexes)
        if label not in full:
            continue
        for ent, arr, dims in (
            ("eta_zt", sim.eta_zt_m, ["time", "z"]),
            ("vz_rt", sim.vz_mid_m_s, ["time", "r"]),
        ):
            lo, hi = float(np.min(arr)), float(np.max(arr))
            if hi <= lo:
                hi = lo + max(abs(lo), 1e-12)
            # the viewer assumes [0, 1] for float tensors without a range
            rec.log(f"/fields/{label}/{ent}", rr.Tensor(arr, dim_names=dims, value_range=(lo, hi)), static=True)
            if label in pictured:
                picture = field_map(sim, _judged_mask(content, sim), ent)
                rec.log(f"/field_maps/{label}/{ent}", rr.Image(picture), static=True)
    _profiles(content, rec)
    _loops(content, rec)
    for ref in content.references:
        sim = content.simulations[ref.simulation]
        qty = quantity_of(ref.column)
        ent = f"/{qty}/measured/{ref.name}"
        t = sim.time_s[_judged_mask(content, sim)][[0, -1]]
        rec.log(
            ent,
            rr.SeriesPoints(
                colors=[MEASURED],
                names=[f"{ref.name}: {ref.kind} {ref.value:.4g} {ref.unit}"],
                markers=["cross"],
                marker_sizes=[7.0],
            ),
            static=True,
        )
        _series(rec, content, sim, ent, t, [ref.value * _scale(qty)] * 2)
    _judged_numbers(content, rec)
    _judged_bars(content, rec)
    log_networks_rrd(rec, content, networks, functools.partial(_series, indexes=indexes))
    models = sorted({m.model or "" for m in content.measured if m.group == "reference"})
    for ms in content.measured:
        qty = quantity_of(ms.column)
        ent = f"/{qty}/{ms.group}/{ms.name}"
        name = ms.name.split("/")[-1]
        if ms.group == "reference":  # results of another model: a line, one colour per model
            color = REFERENCE[models.index(ms.model or "") % len(REFERENCE)]
            who = (ms.model or "another model").split(" (")[0]
            rec.log(
                ent, rr.SeriesLines(colors=[color], names=[f"{who} (by others): {name}"], widths=[2.0]), static=True
            )
        else:
            rec.log(
                ent,
                rr.SeriesPoints(
                    colors=[MEASURED], names=[f"{name} ({ms.kind})"], markers=["circle"], marker_sizes=[3.0]
                ),
                static=True,
            )
        sim = content.simulations.get(ms.simulation or "", next(iter(content.simulations.values())))
        t = sim.in_last_cycle(ms.time_s)
        order = np.argsort(t)
        _series(rec, content, sim, ent, t[order], ms.values[order] * _scale(qty))
    rec.log(
        "/metrics", rr.TextDocument(metrics_markdown(content.metrics), media_type=rr.MediaType.MARKDOWN), static=True
    )
    rec.log(
        "/provenance",
        rr.TextDocument(provenance_markdown(content.metrics, provenance_extra), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    rec.flush()
    data = stream.read(flush=True) or b""
    rec.disconnect()
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _range(content: RunContent, quantity: str) -> tuple[float, float]:
    """The y range of a quantity's view: all its series and references, with a 5 % margin
    (given explicitly, so the view opens fitted)."""
    vals = [sim.probes[c] for sim in content.simulations.values() for c, q in PROBES_RECORDED if q == quantity]
    vals += [np.array([r.value]) for r in content.references if quantity_of(r.column) == quantity]
    vals += [m.values for m in content.measured if quantity_of(m.column) == quantity]
    vals = [np.asarray(v, float) * _scale(quantity) for v in vals]
    lo = float(min(v.min() for v in vals))
    hi = float(max(v.max() for v in vals))
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
    return lo - pad, hi + pad


def blueprint(content: RunContent, networks: dict | None = None) -> rrb.Blueprint:
    """The default layout: time series on top, profiles and loops, then fields and metrics;
    a network run adds a row with its tree and per-vessel series (``network_view``)."""
    # the pressure drop P(0) − P(L) has its own view where a reference gives it
    present = {q for _, q in PROBES_RECORDED if q != "pressure_drop"}
    if any(m.column == "pressure_drop_pa" for m in content.measured):
        present.add("pressure_drop")
    # of three or more simulations the views open on the mid-tube probes (the judged site; the
    # inlet's and outlet's series stay in the recording, a view's entity filter away)
    hidden = []
    if len(content.simulations) > 2:
        hidden = [
            (q, label, c)
            for label in content.simulations
            for c, q in PROBES_RECORDED
            if "_inlet_" in c or "_outlet_" in c
        ]
    series: list = []
    for q in QUANTITIES:
        if q not in present:
            continue
        drop = [f"- /{q}/simulated/{label}/{c}" for qq, label, c in hidden if qq == q]
        shown = sum(1 for c, qq in PROBES_RECORDED if qq == q) * len(content.simulations) - len(drop)
        shown += sum(1 for m in content.measured if quantity_of(m.column) == q)
        # time series views show the whole timeline by default (Rerun's visible-time-range docs)
        series.append(
            rrb.TimeSeriesView(
                origin=f"/{q}",
                contents=["$origin/**", *drop],
                name=f"{VIEW_NAMES.get(q, q.replace('_', ' '))} [{DISPLAY.get(q, (UNITS[q], 1.0))[0]}]",
                axis_y=rrb.ScalarAxis(range=_range(content, q)),
                # a legend for a few series; more would cover the plot (hover names each line)
                plot_legend=rrb.PlotLegend(corner="RightBottom", visible=shown <= 6),
            )
        )
    if judges_any(content.metrics["metrics"]):
        # every judged metric against its threshold, readable at a glance (the numbers over their
        # references stay under /judged, one view away)
        series.append(
            rrb.Spatial2DView(
                origin="/judged_bars", name="judged metrics: score / threshold (log)", visual_bounds=BARS_BOUNDS
            )
        )
    labels = _in_full(content)
    fields = []
    for label in labels[:2]:  # the first two simulations' fields (the views are large)
        for ent, name in (
            ("eta_zt", f"η(z,t) [m] {label}: z down, t across"),
            ("vz_rt", f"v_z(r,t) mid [m/s] {label}: r down, t across"),
        ):
            # the picture with axes and colour scale first; the tensor (values on hover) beside it
            fields.append(
                rrb.Tabs(
                    rrb.Spatial2DView(origin=f"/field_maps/{label}/{ent}", name=f"{label}: {FIELD_MAPS[ent][0]}"),
                    rrb.TensorView(
                        origin=f"/fields/{label}/{ent}",
                        name=name,
                        slice_selection=rrb.TensorSliceSelection(width=0, height=1),
                        scalar_mapping=rrb.TensorScalarMapping(colormap="viridis"),
                        view_fit="fill",
                    ),
                    active_tab=0,
                )
            )
    bounds = rrb.VisualBounds2D(x_range=[-0.2, 1.05], y_range=[-1.12, 0.22])
    return rrb.Blueprint(
        rrb.Vertical(
            # two rows, at most four across: each view wide enough for its time axis, no empty cells
            rrb.Grid(*series, grid_columns=min(4, math.ceil(len(series) / 2))),
            rrb.Horizontal(
                rrb.Spatial2DView(origin="/profiles/vz", name="v_z(r) at mid-tube", visual_bounds=bounds),
                rrb.Spatial2DView(origin="/profiles/vr_mm_s", name="v_r(r) at mid-tube", visual_bounds=bounds),
                rrb.Spatial2DView(
                    origin="/loops/pressure_diameter", name="pressure–diameter loop", visual_bounds=bounds
                ),
                rrb.Spatial2DView(origin="/loops/stress_strain", name="stress–strain loop (8.1)", visual_bounds=bounds),
            ),
            rrb.Horizontal(
                *fields,
                rrb.TextDocumentView(origin="/metrics", name="metrics"),
                rrb.TextDocumentView(origin="/provenance", name="provenance"),
            ),
            *([rrb.Horizontal(*network_views(networks))] if networks else []),
            # the time series' two rows tall enough for the y axis to label its values (a plot
            # labels only ticks it has room for: at ~110 px a diameter's 12-18 mm showed none)
            row_shares=[6, 3, 3] + ([3] if networks else []),
        ),
        # opens on the judged part (timeline "cycle"), where the comparison is made
        rrb.TimePanel(state="collapsed", timeline="cycle", play_state="paused"),
        collapse_panels=True,
    )
