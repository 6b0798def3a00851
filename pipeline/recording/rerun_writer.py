"""The Rerun recording (``recording.rrd``) of a run, with its default blueprint.

Layout of entity paths (time axis ``time``, a duration in seconds):

* ``/<quantity>/simulated/<label>/<probe>``  whole probe series (``send_columns``), lines;
* ``/<quantity>/measured/<name>``            dataset series and reported values, points;
* ``/<quantity>/reference/<name>``           results of another model (a benchmark's 3D
  solution, a 1D scheme) placed as compared beside a simulation's last cycle, lines;
* ``/profiles/vz/<label>``, ``/profiles/vr_mm_s/<label>``  mid-tube profiles over time
  (x = velocity, y = r/R);
* ``/loops/pressure_diameter/<label>``      last-cycle loop, normalised to a unit box, and
  its moving point; ``/loops/stress_strain/<label>`` with τ, e of (8.1);
* ``/fields/<label>/eta_zt``, ``/fields/<label>/vz_rt``  space–time fields as tensors;
* ``/metrics``, ``/provenance``              markdown documents.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..metrics import stress_strain_8_1
from ..units import unit_of_column
from .content import PROBES_RECORDED, RunContent, SimulatedRun
from .text import metrics_markdown, provenance_markdown

__all__ = ["write_rrd", "blueprint", "PALETTE"]

#: colours of the simulations in their order; measured data is always red
PALETTE = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (255, 127, 14))
MEASURED = (214, 39, 40)
#: colours of the results of other models (a benchmark's references): black, then greys
REFERENCE = ((0, 0, 0), (127, 127, 127), (90, 60, 40))
QUANTITIES = ("pressure", "pressure_drop", "diameter", "displacement", "flow", "axial_velocity")
UNITS = {q: unit_of_column(next(c for c, g in PROBES_RECORDED if g == q)) for q in QUANTITIES}


def _up(points: np.ndarray) -> np.ndarray:
    """2D views draw y downwards (image convention); flip so that up is up."""
    return points * np.array([1.0, -1.0])


def _normalise(a: np.ndarray) -> np.ndarray:
    span = float(np.ptp(a))
    return (a - a.mean()) / (span if span > 0 else 1.0)


def _loop(sim: SimulatedRun, x: np.ndarray, y: np.ndarray, path: str, rec: rr.RecordingStream, color) -> None:
    sel = sim.last_cycle()
    xs, ys = _normalise(x[sel]), _normalise(y[sel])
    pts = _up(np.column_stack([xs, ys]))
    rec.log(
        path + "/curve", rr.LineStrips2D([np.vstack([pts, pts[:1]])], colors=[color], labels=[sim.label]), static=True
    )
    times = sim.time_s[sel]
    rec.send_columns(
        path + "/point",
        indexes=[rr.TimeColumn("time", duration=times)],
        columns=rr.Points2D.columns(positions=pts, colors=np.tile(color, (len(pts), 1)), radii=np.full(len(pts), 0.02)),
    )


def _profiles(sim: SimulatedRun, rec: rr.RecordingStream, color) -> None:
    y = sim.r_mid_m / sim.radius_m  # (n_times, n_r): the physical radius over R
    n = sim.time_s.size
    sel = np.nonzero(sim.last_cycle())[0]
    peak = int(sel[np.argmax(sim.probes["flow_mid_m3_s"][sel])])
    for name, arr, scale in (("vz", sim.vz_mid_m_s, 1.0), ("vr_mm_s", sim.vr_mid_m_s, 1e3)):
        # (n_times, n_r, 2): one strip of n_r points per time; y flipped so that up is up
        strips = np.stack([scale * arr, -y], axis=-1)
        # a static reference so that the view is not empty at t = 0: the profile at the
        # peak flow of the last cycle, thin and grey
        rec.log(
            f"/profiles/{name}/{sim.label}_at_peak_flow",
            rr.LineStrips2D(
                [strips[peak]],
                colors=[(150, 150, 150)],
                radii=[0.002],
                labels=[f"{sim.label} at t = {sim.time_s[peak]:.3f} s"],
            ),
            static=True,
        )
        rec.send_columns(
            f"/profiles/{name}/{sim.label}",
            indexes=[rr.TimeColumn("time", duration=sim.time_s)],
            columns=rr.LineStrips2D.columns(
                strips=strips,  # type: ignore[arg-type]  # an (n, n_r, 2) array is n strips
                colors=np.tile(color, (n, 1)),
            ).partition(np.ones(n, dtype=int)),
        )


def write_rrd(content: RunContent, path, provenance_extra: dict | None = None) -> None:
    """Write ``path`` (the caller renames it into place)."""
    rec = rr.RecordingStream(
        application_id=f"arterial-fsi-{content.experiment}",
        recording_id=content.run_id,
        send_properties=False,  # a start time would make two recordings of one run differ
    )
    rec.save(str(path), default_blueprint=blueprint(content))
    for i, (label, sim) in enumerate(sorted(content.simulations.items())):
        color = PALETTE[i % len(PALETTE)]
        idx = [rr.TimeColumn("time", duration=sim.time_s)]
        for col, qty in PROBES_RECORDED:
            ent = f"/{qty}/simulated/{label}/{col}"
            rec.log(
                ent, rr.SeriesLines(colors=[color], names=[f"{label} {col} (simulated)"], widths=[1.5]), static=True
            )
            rec.send_columns(ent, indexes=idx, columns=rr.Scalars.columns(scalars=sim.probes[col]))
        _profiles(sim, rec, color)
        d, p = sim.probes["diameter_mid_m"], sim.probes["pressure_mid_pa"]
        _loop(sim, d, p, f"/loops/pressure_diameter/{label}", rec, color)
        tau, strain = stress_strain_8_1(p, sim.probes["eta_mid_m"], sim.radius_m, sim.thickness_m)
        _loop(sim, strain, tau, f"/loops/stress_strain/{label}", rec, color)
        rec.log(f"/fields/{label}/eta_zt", rr.Tensor(sim.eta_zt_m, dim_names=["time", "z"]), static=True)
        rec.log(f"/fields/{label}/vz_rt", rr.Tensor(sim.vz_mid_m_s, dim_names=["time", "r"]), static=True)
    qty_of = dict(PROBES_RECORDED)
    for ref in content.references:
        sim = content.simulations[ref.simulation]
        ent = f"/{qty_of.get(ref.column, 'other')}/measured/{ref.name}"
        t = sim.time_s[sim.last_cycle()][[0, -1]]
        rec.log(
            ent,
            rr.SeriesPoints(
                colors=[MEASURED],
                names=[f"{ref.name} ({ref.kind}: {ref.source})"],
                markers=["cross"],
                marker_sizes=[6.0],
            ),
            static=True,
        )
        rec.send_columns(
            ent, indexes=[rr.TimeColumn("time", duration=t)], columns=rr.Scalars.columns(scalars=[ref.value] * 2)
        )
    models = sorted({m.model or "" for m in content.measured if m.group == "reference"})
    for ms in content.measured:
        ent = f"/{qty_of.get(ms.column, 'other')}/{ms.group}/{ms.name}"
        if ms.group == "reference":  # results of another model: a line, one colour per model
            color = REFERENCE[models.index(ms.model or "") % len(REFERENCE)]
            rec.log(
                ent,
                rr.SeriesLines(colors=[color], names=[f"{ms.name} (simulated by another model)"], widths=[2.0]),
                static=True,
            )
        else:
            rec.log(
                ent,
                rr.SeriesPoints(
                    colors=[MEASURED], names=[f"{ms.name} ({ms.kind})"], markers=["circle"], marker_sizes=[3.0]
                ),
                static=True,
            )
        sim = content.simulations.get(ms.simulation or "", next(iter(content.simulations.values())))
        t = sim.in_last_cycle(ms.time_s)
        order = np.argsort(t)
        rec.send_columns(
            ent,
            indexes=[rr.TimeColumn("time", duration=t[order])],
            columns=rr.Scalars.columns(scalars=ms.values[order]),
        )
    rec.log(
        "/metrics", rr.TextDocument(metrics_markdown(content.metrics), media_type=rr.MediaType.MARKDOWN), static=True
    )
    rec.log(
        "/provenance",
        rr.TextDocument(provenance_markdown(content.metrics, provenance_extra), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    rec.flush()
    rec.disconnect()


def _range(content: RunContent, quantity: str) -> tuple[float, float]:
    """The y range of a quantity's view: all its series and references, with a 5 % margin
    (given explicitly, so the view opens fitted)."""
    vals = [sim.probes[c] for sim in content.simulations.values() for c, q in PROBES_RECORDED if q == quantity]
    vals += [np.array([r.value]) for r in content.references if dict(PROBES_RECORDED).get(r.column) == quantity]
    vals += [m.values for m in content.measured if dict(PROBES_RECORDED).get(m.column) == quantity]
    lo = float(min(v.min() for v in vals))
    hi = float(max(v.max() for v in vals))
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
    return lo - pad, hi + pad


def blueprint(content: RunContent) -> rrb.Blueprint:
    """The default layout: time series on top, profiles and loops, then fields and metrics."""
    # the pressure drop P(0) − P(L) has its own view where a reference gives it
    present = {q for _, q in PROBES_RECORDED if q != "pressure_drop"}
    if any(m.column == "pressure_drop_pa" for m in content.measured):
        present.add("pressure_drop")
    # time series views show the whole timeline by default (Rerun's visible-time-range docs)
    series = [
        rrb.TimeSeriesView(
            origin=f"/{q}",
            name=f"{q.replace('_', ' ')} [{UNITS[q]}]",
            axis_y=rrb.ScalarAxis(range=_range(content, q)),
        )
        for q in QUANTITIES
        if q in present
    ]
    labels = sorted(content.simulations)
    fields = []
    for label in labels:
        for ent, name in (
            ("eta_zt", f"η(z,t) [m] {label}: z down, t across"),
            ("vz_rt", f"v_z(r,t) mid [m/s] {label}: r down, t across"),
        ):
            fields.append(
                rrb.TensorView(
                    origin=f"/fields/{label}/{ent}",
                    name=name,
                    slice_selection=rrb.TensorSliceSelection(width=0, height=1),
                    scalar_mapping=rrb.TensorScalarMapping(colormap="viridis"),
                    view_fit="fill",
                )
            )
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Grid(*series),
            rrb.Horizontal(
                rrb.Spatial2DView(origin="/profiles/vz", name="v_z(r) at mid-tube [m/s] vs r/R"),
                rrb.Spatial2DView(origin="/profiles/vr_mm_s", name="v_r(r) at mid-tube [mm/s] vs r/R"),
                rrb.Spatial2DView(origin="/loops/pressure_diameter", name="pressure–diameter loop (normalised)"),
                rrb.Spatial2DView(origin="/loops/stress_strain", name="stress–strain loop (8.1) (normalised)"),
            ),
            rrb.Horizontal(
                *fields,
                rrb.TextDocumentView(origin="/metrics", name="metrics"),
                rrb.TextDocumentView(origin="/provenance", name="provenance"),
            ),
            row_shares=[3, 3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline="time", play_state="paused"),
        collapse_panels=True,
    )
