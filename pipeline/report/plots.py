"""The report's figures (matplotlib, Agg): one figure per experiment, deterministic PNG."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..display import judged_ratio, verdict_colour  # noqa: E402
from ..metrics import stress_strain_8_1  # noqa: E402
from ..runfolder import RunContent  # noqa: E402
from ..units import MMHG_PA  # noqa: E402
from .figure_files import FIGURE_FILE, JUDGED_FILE, drawn_png, has_references, save_png  # noqa: E402
from .figure_text import plain_log_labels  # noqa: E402

__all__ = [
    "experiment_figure",
    "benchmark_figure",
    "judged_figure",
    "figure_for_run",
]


#: the simulations' colours (the aortic bifurcation draws six: none repeats before the seventh;
#: no red, the measurements', and no black or grey, the references')
COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2", "#bcbd22")
MEASURED = "#d62728"


def experiment_figure(content: RunContent, path: Path) -> None:
    """Six panels: pressure and diameter over the last cycle, the pressure–diameter loop,
    the stress–strain loop (8.1), v_z(r) and v_r(r) at mid-tube, and η(z, t)."""
    sims = sorted(content.simulations.items())
    fig, ax, a_d, bar = _experiment_canvas()
    a_p, a_loop, a_ss = ax[0]
    a_vz, a_vr, a_eta = ax[1]
    for a in (*ax.flat, a_d):  # what the previous experiment drew
        _clear(a)
    for i, (label, s) in enumerate(sims):
        c = COLORS[i % len(COLORS)]
        sel = s.last_cycle()
        t = s.time_s[sel] - s.time_s[sel][0]
        p = s.probes["pressure_mid_pa"][sel]
        d = s.probes["diameter_mid_m"][sel]
        a_p.plot(t, p / MMHG_PA, color=c, lw=1.8, label=f"{label}: p − p_ref at mid (simulated)")
        a_d.plot(t, d * 1e3, color=c, lw=1.2, ls="--", label=f"{label}: diameter at mid (simulated)")
        a_loop.plot(d * 1e3, p / MMHG_PA, color=c, lw=1.5, label=label)
        tau, e = stress_strain_8_1(p, s.probes["eta_mid_m"][sel], s.radius_m, s.thickness_m)
        a_ss.plot(e, tau / 1e3, color=c, lw=1.5, label=label)
        idx = np.nonzero(sel)[0]
        for k, frac in enumerate((0.0, 0.25, 0.5, 0.75)):
            j = idx[min(len(idx) - 1, int(frac * len(idx)))]
            kw = dict(color=c, alpha=0.35 + 0.65 * (k + 1) / 4, lw=1.3)
            a_vz.plot(s.vz_mid_m_s[j], s.r_mid_m[j] * 1e3, label=f"{label}, t = {s.time_s[j]:.2f} s", **kw)
            a_vr.plot(s.vr_mid_m_s[j] * 1e3, s.r_mid_m[j] * 1e3, **kw)
    for ref in content.references:
        s = content.simulations[ref.simulation]
        t_end = s.time_s[s.last_cycle()][-1] - s.time_s[s.last_cycle()][0]
        if ref.column == "eta_mid_m":
            value = 2 * (s.radius_m + ref.value) * 1e3
            a_d.plot(
                [0, t_end],
                [value, value],
                color=MEASURED,
                ls=":",
                marker="x",
                label=f"{ref.name}: 2(R + {ref.value:g} m) ({ref.kind})",
            )
    # reported maxima of the velocity field, where the profiles are drawn
    for m in content.metrics["metrics"]:
        ref = m.get("reference")
        if m.get("extract") != "field_max" or not ref:
            continue
        axis, scale, unit = (a_vz, 1.0, "m/s") if m["args"].get("quantity") == "vz" else (a_vr, 1e3, "mm/s")
        for sign in (1.0, -1.0) if axis is a_vr else (1.0,):
            axis.axvline(
                sign * ref["value"] * scale,
                color=MEASURED,
                ls=":",
                lw=1.5,
                label=f"{ref['kind']} max |v| = {ref['value'] * scale:g} {unit}" if sign > 0 else None,
            )
    # the other judged numbers with a reference, written where the loops are

    rows = [
        r
        for r in content.judged_rows()
        if r["id"] not in {m["id"] for m in content.metrics["metrics"] if m.get("extract") == "field_max"}
    ]
    if rows:
        text = "\n".join(
            f"{r['id']}: {r['value']:.4g} {r['unit']} (this model); {r['reference']:.4g} ({r['kind']})"
            for r in rows[:6]
        )
        a_loop.text(
            0.02,
            0.98,
            text,
            transform=a_loop.transAxes,
            fontsize=8,
            va="top",
            color=MEASURED,
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "none"},
        )
    for ms in content.measured:
        s = next(iter(content.simulations.values()))
        t = np.mod(ms.time_s, s.period_s)
        if ms.column == "diameter_mid_m":
            a_d.plot(t, ms.values * 1e3, ls="none", marker="o", ms=3, color=MEASURED, label=f"{ms.name} ({ms.kind})")
        if ms.column == "pressure_mid_pa":
            a_p.plot(
                t, ms.values / MMHG_PA, ls="none", marker="o", ms=3, color=MEASURED, label=f"{ms.name} ({ms.kind})"
            )
    a_p.set(
        xlabel="time in the last cycle [s]",
        ylabel="pressure p − p_ref at mid-tube [mmHg]",
        title="pressure and diameter",
    )
    a_d.set_ylabel("diameter at mid-tube [mm]")
    h1, l1 = a_p.get_legend_handles_labels()
    h2, l2 = a_d.get_legend_handles_labels()
    a_p.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower center", framealpha=0.85)
    a_loop.set(xlabel="diameter [mm]", ylabel="pressure p − p_ref [mmHg]", title="pressure–diameter loop (last cycle)")
    a_loop.legend(fontsize=9, loc="lower right")
    a_ss.set(xlabel="strain e = (R + η)/R [-]", ylabel="stress τ of (8.1) [kPa]", title="stress–strain loop (8.1)")
    a_ss.legend(fontsize=9, loc="lower right")
    a_vz.set(xlabel="v_z [m/s]", ylabel="r [mm]", title="axial velocity at mid-tube")
    a_vz.legend(fontsize=8, loc="lower left", framealpha=0.85)
    if a_vr.get_legend_handles_labels()[0]:
        a_vr.legend(fontsize=8, loc="lower right", framealpha=0.85)
    a_vr.set(xlabel="v_r [mm/s]", ylabel="r [mm]", title="radial velocity at mid-tube")
    label, s = sims[-1]
    # an image (one pixel per output time and node): much cheaper to draw than a mesh
    im = a_eta.imshow(
        (s.eta_zt_m * 1e3).T,
        origin="lower",
        aspect="auto",
        cmap="viridis",
        extent=(s.time_s[0], s.time_s[-1], s.z_m[0] * 1e2, s.z_m[-1] * 1e2),
        interpolation="nearest",
    )
    bar.update_normal(im)
    a_eta.set(xlabel="time [s]", ylabel="z [cm]", title=f"η(z, t), {label}")
    for a in (a_p, a_loop, a_ss, a_vz, a_vr):
        a.grid(alpha=0.3)
    save_png(fig, path)


def _clear(ax) -> None:
    """Remove what an earlier figure drew on the reused axes ``ax`` (lines, patches, texts,
    images, legend): its data limits are then those of what is drawn next, as on new axes."""
    for artist in [*ax.lines, *ax.patches, *ax.texts, *ax.images]:
        artist.remove()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    ax.relim()


@functools.cache
def _experiment_canvas():
    """The figure of :func:`experiment_figure`, made once per process and drawn on again
    (each drawing clears what the previous one drew, :func:`_clear`): its axes, twin axes,
    colour bar and tick artists are made once, and its fixed texts are laid out once, about
    a fifth of the figure's processor time; the picture is the one a new figure draws
    (tests/test_report.py). Returns (figure, the 2 x 3 axes, the diameter's twin axes, the
    colour bar of η)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 8.5), dpi=80)
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 3)
    a_d = ax[0, 0].twinx()
    first = ax[1, 2].imshow(np.zeros((2, 2)), origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
    bar = fig.colorbar(first, ax=ax[1, 2], label="η [mm]")
    # fixed margins: tight_layout would draw the figure once more only to measure it
    fig.subplots_adjust(left=0.05, right=0.96, bottom=0.07, top=0.95, wspace=0.32, hspace=0.32)
    return fig, ax, a_d, bar


REFERENCE_STYLES = (("#000000", "-"), ("#7f7f7f", "--"), ("#8c564b", ":"))


def _benchmark_rows(content: RunContent) -> list[tuple[str, list[tuple[str, str]], str | None]]:
    """The rows of the benchmark figure: (title, [(simulation, site)], the label the
    references of the row are placed beside). A single vessel has one row, every simulation
    in it, the references of the first simulation they are placed beside; a network has one
    row per judged site (``"<vessel>"`` or ``"<vessel>@<site>"``, the placements of the
    references), every network simulation at that site, the references of the first."""
    sims = sorted(content.simulations)
    placements = [ms.simulation for ms in content.measured if ms.group == "reference" and ms.simulation]
    if not any("/" in label for label in sims):
        placed = next((label for label in sims if label in placements), None)
        return [("", [(label, "mid") for label in sims], placed)]
    order = {v: i for i, v in enumerate(content.simulations)}
    rows: dict[str, tuple[list[tuple[str, str]], str | None]] = {}
    for place in sorted(set(placements), key=lambda p: (order.get(p.split("@")[0], len(order)), p)):
        at = place.partition("/")[2]
        vessel, _, site = at.partition("@")
        if at not in rows:
            members = [(label, site or "mid") for label in sims if label.split("/", 1)[1:] == [vessel]]
            rows[at] = (members, place)
    return [(key, members, placed) for key, (members, placed) in rows.items()]


def benchmark_figure(content: RunContent, path: Path) -> None:
    """Pressure, flow and radius change (from the cycle's minimum) over the judged cycle —
    and, for a single vessel, the pressure drop P(0) − P(L) — every simulation beside the
    references it was compared with: a single vessel's at mid-vessel in one row, a network's
    one row per judged site (:func:`_benchmark_rows`). The references are drawn as aligned
    on the row's first simulation's flow (each simulation was judged with its own alignment,
    whose shift is a metric)."""
    from ..sites import site_probes

    rows = _benchmark_rows(content)
    models = sorted({ms.model or "" for ms in content.measured if ms.group == "reference"})
    network = any(title for title, _, _ in rows)
    panels = [
        ("pressure_mid_pa", "pressure [kPa]", 1e-3, True),
        ("flow_mid_m3_s", "flow [ml/s]", 1e6, False),
        ("eta_mid_m", "radius change [mm]", 1e3, False),
    ]
    if not network:
        panels.append(("pressure_drop_pa", "P(0) − P(L) [kPa]", 1e-3, False))
    # the rows of a network share their time axes (each row the same judged cycle): the time's
    # ticks and label only under the last row, where each row repeated them
    fig, axes = plt.subplots(
        len(rows), len(panels), figsize=(4.25 * len(panels), 4.2 * len(rows)), dpi=80, squeeze=False, sharex="col"
    )
    for row, (ax, (title, members, placed)) in enumerate(zip(axes, rows, strict=True)):
        for k, (label, site) in enumerate(members):
            s = content.simulations[label]
            sel = s.last_cycle()
            t = s.time_s[sel] - (s.time_s[-1] - s.period_s)
            probes = site_probes(s.probes, site)
            sec = content.metrics["configurations"][label.split("/")[0]]
            # a vessel of a network ("<simulation>/<vessel>") has the network's reference pressure
            p_ref = float(
                sec["network"]["reference_pressure_pa"] if "network" in sec else sec["vessel"]["reference_pressure_pa"]
            )
            eta_min = float(probes["eta_mid_m"][sel].min())
            here = label if site == "mid" else f"{label}@{site}"
            for a, (column, _, scale, absolute) in zip(ax, panels, strict=True):
                shift = (p_ref if absolute else 0.0) - (eta_min if column == "eta_mid_m" else 0.0)
                a.plot(
                    t,
                    (probes[column][sel] + shift) * scale,
                    color=COLORS[k % len(COLORS)],
                    lw=1.8,
                    label=f"{label.split('/')[0]} (this model)",
                )
                if placed != here:
                    continue
                for ms in content.measured:
                    if ms.group != "reference" or ms.simulation != here or ms.column != column:
                        continue
                    color, ls = REFERENCE_STYLES[models.index(ms.model or "") % len(REFERENCE_STYLES)]
                    tt = np.mod(ms.time_s, s.period_s)
                    order = np.argsort(tt)
                    name = (ms.model or ms.name).split(" (")[0]
                    a.plot(
                        tt[order],
                        (ms.values[order] + shift) * scale,
                        color=color,
                        ls=ls,
                        lw=1.3,
                        label=f"{name} (by others)",
                    )
        where = f"{title.replace('@', ' at the ')}: " if title else "at mid: "
        for a, (_, unit, _, _) in zip(ax, panels, strict=True):
            a.set_ylabel(where + unit if a is ax[0] else unit)
            if row == len(rows) - 1:
                a.set_xlabel("time in the judged cycle [s]")
            a.set_title(where.rstrip(": ") + ", " + unit.split(" [")[0], fontsize=10)
            a.grid(alpha=0.3)
    if network:  # one legend for every row (the same simulations, in the same colours)
        handles, labels = axes[0][1].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=min(3, len(labels)), fontsize=9, frameon=False)
    else:
        axes[0][1].legend(fontsize=9, loc="upper right")  # the flow's diastole leaves the upper right free
    bottom = (0.13 if not network else 0.13 + 0.05 * math.ceil(len(labels) / 3)) / len(rows)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=bottom, top=1 - 0.06 / len(rows), wspace=0.28, hspace=0.35)
    save_png(fig, path)
    plt.close(fig)


def sweep_figure(content: RunContent, path: Path) -> None:
    """The expansion judged against the free-boundary problem over an amplitude sweep: one
    panel per compared quantity, the error of every candidate family against its reference
    family over δ = max|η|/R (log–log), with the slopes δ and δ² for the eye; the pairs are
    those of the experiment's ``amplitude_order`` metrics, the errors recomputed from the
    runs by :func:`pipeline.regime.expansion_error`."""
    from .. import regime

    pairs: dict[str, list[tuple[str, str]]] = {}
    for m in content.metrics["metrics"]:
        if m.get("extract") == "amplitude_order":
            a = m["args"]
            pairs.setdefault(a["quantity"], [])
            if (a["reference"], a["candidate"]) not in pairs[a["quantity"]]:
                pairs[a["quantity"]].append((a["reference"], a["candidate"]))
    quantities = [q for q in regime.QUANTITIES if q in pairs]
    fig, ax = plt.subplots(1, len(quantities), figsize=(4.4 * len(quantities), 4.4), dpi=80, squeeze=False)
    titles = {
        "eta": "η at mid-tube",
        "pressure": "p at mid-tube",
        "flow": "Q at mid-tube",
        "axis_velocity": "v_z on the axis",
        "profile": "v_z(r) at mid-tube (common radii)",
    }
    refs = sorted({r for q in quantities for r, _ in pairs[q]})
    for col, q in enumerate(quantities):
        a = ax[0, col]
        guides: list[tuple[float, float, int]] = []
        for ref, cand in pairs[q]:
            fam_r = sorted(
                (k for k in content.simulations if k.rsplit("-", 1)[0] == ref), key=lambda k: int(k.rsplit("-", 1)[1])
            )
            fam_c = [f"{cand}-{k.rsplit('-', 1)[1]}" for k in fam_r]
            d = np.array([regime.amplitude(content.simulations[k]) for k in fam_r])
            e = np.array(
                [
                    regime.expansion_error(content.simulations[r], content.simulations[c], q)
                    for r, c in zip(fam_r, fam_c, strict=True)
                ]
            )
            cfg = content.metrics["configurations"][fam_c[0]]
            zeroth = "delta" not in cfg["model"]["corrections"]
            fl, ves = cfg["fluid"], cfg["vessel"]
            alpha = regime.womersley(
                ves["radius_m"], 1.0 / content.simulations[fam_r[0]].period_s, fl["density_kg_m3"], fl["viscosity_pa_s"]
            )
            a.loglog(
                d,
                e,
                color=COLORS[refs.index(ref) % len(COLORS)],
                ls="--" if zeroth else "-",
                marker="o" if zeroth else "s",
                ms=4,
                label=f"{'zeroth order' if zeroth else 'with the δ-correction'}, α = {alpha:.1f}",
            )
            guides.append((d[0], e[0], 1 if zeroth else 2))
        # the slopes δ and δ², through the first point of the first family of each kind
        xl, yl = a.get_xlim(), a.get_ylim()
        for x0, y0, power in guides[:2]:
            xs = np.array([x0, xl[1]])
            a.loglog(xs, 0.5 * y0 * (xs / x0) ** power, color="#999999", lw=0.9, ls=":")
            a.annotate(
                f"∝ δ{'²' if power == 2 else ''}",
                (xs[1], 0.5 * y0 * (xs[1] / x0) ** power),
                fontsize=8,
                color="#777777",
                ha="right",
                va="top",
            )
        a.set_xlim(xl)
        a.set_ylim(yl)
        for axis in (a.xaxis, a.yaxis):  # after the last loglog, which labels its axes anew
            plain_log_labels(axis)
        a.set(xlabel="δ = max|η|/R (free-boundary run) [-]", ylabel="relative error [-]", title=titles.get(q, q))
        a.grid(alpha=0.3, which="both")
    ax[0, 0].legend(fontsize=9, loc="lower right")
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.13, top=0.91, wspace=0.3)
    save_png(fig, path)
    plt.close(fig)


#: figures an experiment can ask for by ``[experiment] figure``
FIGURES = {"amplitude-sweep": sweep_figure}


def figure_for_run(folder, content: RunContent | None = None) -> Path:
    """Draw the report figures of a finished run folder: ``figure.png`` and, when the
    experiment judges anything, ``judged.png`` (:func:`judged_figure`), each written to a
    temporary name and renamed. Returns the path of ``figure.png``."""
    from ..runfolder import load_run

    folder = Path(folder)
    content = content if content is not None else load_run(folder)
    chosen = FIGURES.get(content.metrics.get("figure") or "")
    if chosen is None:
        chosen = benchmark_figure if has_references(content) else experiment_figure
    drawn_png(lambda tmp: chosen(content, tmp), folder / FIGURE_FILE)
    if not drawn_png(lambda tmp: judged_figure(content, tmp), folder / JUDGED_FILE):
        (folder / JUDGED_FILE).unlink(missing_ok=True)  # an earlier one no longer says anything
    return folder / FIGURE_FILE


def judged_figure(content: RunContent, path: Path) -> bool:
    """The error panel of an experiment: every judged metric's distance from its threshold
    (:func:`judged_ratio`, log scale; the line at 1 is the threshold), green when it passes,
    red when it fails, orange for a declared known gap. False (nothing drawn) when the
    experiment judges nothing."""
    rows = [(m["id"], judged_ratio(m), m) for m in content.metrics["metrics"]]
    judged = [(i, r, m) for i, r, m in rows if r is not None]
    if not judged:
        return False
    height = 1.3 + 0.24 * len(judged)  # [in]: the bars, and fixed room for the title and the axis
    fig, ax = _judged_axes()
    _clear(ax)
    ax.set_xscale("linear")  # the bars are laid out on a linear axis, as on a new figure
    fig.set_size_inches(9, height)
    y = np.arange(len(judged))[::-1]
    vals = np.array([min(max(float(r), 1e-6), 1e6) for _, r, _ in judged if r is not None])
    colors = [verdict_colour(m) for _, _, m in judged]
    ax.barh(y, vals, color=colors, height=0.7)
    ax.axvline(1.0, color="#000000", lw=1.0)
    ax.set_xscale("log")
    plain_log_labels(ax.xaxis)  # 10⁻⁴ as text, not mathtext (a fifth of this figure's time)
    # the names as texts where matplotlib puts y tick labels (its transform for them): each is
    # laid out once, where a tick label is laid out three times (for the axis label's place,
    # the offset text's, then to draw it), a fifth of this figure's processor time
    ax.set_yticks(y, [""] * len(y))
    pad = matplotlib.rcParams["ytick.major.pad"] + ax.yaxis.get_tick_padding()  # [pt], as a tick's
    trans, va, ha = ax.get_yaxis_text1_transform(pad)
    for yi, (name, _, _) in zip(y, judged, strict=True):
        ax.text(0.0, yi, name, transform=trans, va=va, ha=ha, fontsize=8)
    ax.grid(alpha=0.3, axis="x", which="both")
    fig.subplots_adjust(left=0.3, right=0.98, bottom=0.75 / height, top=1 - 0.35 / height)
    save_png(fig, path)
    return True


@functools.cache
def _judged_axes():
    """The figure of :func:`judged_figure` and its axes, made once per process with their
    fixed texts and drawn on again at each experiment's height (about a third of the
    figure's processor time; the picture is the one a new figure draws, tests/test_report.py)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 2), dpi=80)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.set_xlabel("score / threshold (≤ 1 passes; interval: distance from its middle / half-width) [-]")
    ax.set_title(
        "judged metrics against their thresholds (green pass, red fail, orange declared known gap)", fontsize=9
    )
    return fig, ax
