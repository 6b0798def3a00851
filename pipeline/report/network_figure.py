"""The network of a run in the report (issue 19): the tree drawn from its topology
(:func:`pipeline.network_layout.tree_layout`), each vessel a line as wide as its radius,
coloured by its systolic pressure and by its mean flow over the judged cycle, with a colour
bar each; and a table of the vessels for a small network.

One figure per topology of an experiment: its simplest model's (:func:`pictured`); the others
on the same tree (the bifurcation's correction sets) give their numbers per vessel in their
tables (a figure costs about half a second of processor time, and six of one tree read
alike)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from ..display import simplest_first
from ..network_layout import SITES, NetworkRun, load_networks
from .figure_files import drawn_png, network_file, save_png, taken_or_drawn

__all__ = ["network_figure", "network_blocks", "network_figures_for_run", "network_file", "pictured"]

#: vessels listed one per row in the report up to this many (ADAN56's 77 are in the figure)
TABLE_MAX = 12


def _per_vessel(net: NetworkRun, judged: np.ndarray) -> dict[str, dict[str, float]]:
    out = {}
    for name, v in net.vessels.items():
        p = np.concatenate([v.site("pressure", s)[judged] for s in SITES])
        q = v.site("flow", "mid")[judged]
        out[name] = {"p_max": float(p.max()), "p_min": float(p.min()), "q_mean": float(q.mean())}
    return out


def network_figure(net: NetworkRun, path: Path, judged: np.ndarray | None = None) -> None:
    """Draw ``net`` into ``path`` (PNG): left coloured by the systolic (largest) pressure along
    each vessel over the judged cycle [kPa], right by its mean mid-vessel flow [ml/s]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import ScalarFormatter

    judged = net.last_cycle() if judged is None else judged
    seg = net.layout()
    stats = _per_vessel(net, judged)
    r = np.array([net.vessels[n].radius_m for n in seg])
    r = np.where(np.isfinite(r), r, np.nanmean(r) if np.isfinite(r).any() else 1.0)
    widths = 1.0 + 5.0 * r / r.max()
    lines = [[s.start, s.end] for s in seg.values()]
    connectors = [list(s.connector) for s in seg.values() if s.connector is not None]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    for ax, (key, factor, title) in zip(
        axes,
        (("p_max", 1e-3, "systolic pressure − p_ref [kPa]"), ("q_mean", 1e6, "mean flow at mid-vessel [ml/s]")),
        strict=True,
    ):
        vals = np.array([stats[n][key] * factor for n in seg])
        if connectors:
            ax.add_collection(LineCollection(connectors, colors="0.6", linewidths=0.8))
        lc = LineCollection(lines, array=vals, cmap="viridis", linewidths=widths, capstyle="butt")
        ax.add_collection(lc)
        bar = fig.colorbar(lc, ax=ax, label=title, shrink=0.85)
        bar.formatter = ScalarFormatter(useOffset=False)  # kPa as read, not as an offset
        bar.update_ticks()
        if len(seg) <= TABLE_MAX:
            for n, s in seg.items():
                ax.annotate(n, ((s.start[0] + s.end[0]) / 2, s.start[1]), textcoords="offset points", xytext=(0, 5),
                            ha="center", fontsize=8)  # fmt: skip
        ax.autoscale()
        ax.invert_yaxis()  # children below their parents, as in the recording
        ax.set_xlabel("distance from the inlet along the vessels [m]")
        ax.set_yticks([])
        ax.set_title(f"{net.label}: {title.split(' [')[0]}")
        ax.margins(0.05, 0.12)
    # fixed margins (tight_layout measured every text of the figure once more for them, a fifth
    # of its processor time): room for the names left of the root and the colour bars' labels
    fig.subplots_adjust(left=0.02, right=0.97, bottom=0.11, top=0.93, wspace=0.08)
    save_png(fig, path)
    plt.close(fig)


_TABLE_HEADER = [
    "vessel",
    "parent",
    "length [mm]",
    "radius [mm]",
    "pressure − p_ref min / max [kPa]",
    "mean flow [ml/s]",
]


def _table_rows(net: NetworkRun, judged: np.ndarray) -> list[list[str]]:
    """One row per vessel of a small network over the judged outputs (:data:`_TABLE_HEADER`)."""
    stats = _per_vessel(net, judged)
    return [
        [
            n,
            v.parent or "(inlet)",
            f"{1e3 * v.length_m:.4g}",
            f"{1e3 * v.radius_m:.4g}",
            f"{1e-3 * stats[n]['p_min']:.4g} / {1e-3 * stats[n]['p_max']:.4g}",
            f"{1e6 * stats[n]['q_mean']:.4g}",
        ]
        for n, v in net.vessels.items()
    ]


def _judged(net: NetworkRun, transient: bool) -> np.ndarray:
    return np.ones(net.time_s.size, dtype=bool) if transient else net.last_cycle()


def _draw_network(net: NetworkRun, transient: bool, tmp: Path) -> None:
    network_figure(net, tmp, _judged(net, transient))


def pictured(nets: dict[str, NetworkRun], configurations: dict[str, dict]) -> dict[str, list[str]]:
    """The simulation drawn for each topology (vessels and parents) among ``nets``, with every
    simulation of its tree (itself first): the simplest model on that tree
    (:func:`pipeline.display.simplest_first`), so that the bifurcation's figure is its zeroth
    order's.

    Parameters
    ----------
    nets : dict
        The network simulations by label (:func:`pipeline.network_layout.load_networks`).
    configurations : dict
        The resolved configuration of each simulation by label (``metrics.json``).
    """
    groups: dict[tuple, list[str]] = {}
    for label in simplest_first(nets, configurations):
        tree = tuple((n, v.parent) for n, v in nets[label].vessels.items())
        groups.setdefault(tree, []).append(label)
    return {same[0]: same for same in groups.values()}


def network_figures_for_run(run_folder: Path, labels, transient: bool, configurations: dict) -> list[Path]:
    """Draw each topology's network figure into the experiment folder (:func:`pictured`,
    :func:`network_file`; by the worker of `pipeline run`, beside figure.png)."""
    out = []
    nets = load_networks(run_folder, labels)
    for label in pictured(nets, configurations):
        net = nets[label]
        final = Path(run_folder) / network_file(label)
        drawn_png(functools.partial(_draw_network, net, transient), final)
        out.append(final)
    return out


def network_blocks(
    run_folder: Path, labels, transient: bool, configurations: dict, img_dir: Path, name: str, figure_no: int
):
    """The report's blocks for the networks of one experiment folder (none for single vessels)
    and the figure count after them (each figure as the worker drew it, else drawn here)."""
    blocks: list[tuple] = []
    nets = load_networks(run_folder, labels)
    for label, same in pictured(nets, configurations).items():
        net = nets[label]
        png = img_dir / f"{name}-network-{label}.png"
        taken_or_drawn(
            Path(run_folder) / network_file(label),
            Path(run_folder),
            png,
            functools.partial(_draw_network, net, transient),
        )
        figure_no += 1
        caption = (
            f"the network of simulation {label} ({len(net.vessels)} vessels), drawn from its topology: each "
            "vessel from where its parent ends, its first daughter continuing the line and the others below, as "
            "long as the vessel and as wide as its radius; coloured by the largest pressure along it (left) and "
            "its mean flow (right) over the judged cycle"
        )
        if len(same) > 1:
            small = len(net.vessels) <= TABLE_MAX
            caption += f". Simulations {', '.join(same[1:])} run on the same tree and are not drawn again" + (
                ": each one's numbers per vessel are in its table below" if small else ""
            )
        blocks.append(("img", f"img/{png.name}", f"Figure {figure_no}. {caption}."))
        blocks.append(("p", f"*Figure {figure_no}.* {caption[0].upper() + caption[1:]}."))
        if len(net.vessels) > TABLE_MAX:
            continue
        for each in same:
            if len(same) > 1:
                blocks.append(("p", f"Vessels of simulation {each}:"))
            blocks.append(("table", _TABLE_HEADER, _table_rows(nets[each], _judged(nets[each], transient))))
    return blocks, figure_no
