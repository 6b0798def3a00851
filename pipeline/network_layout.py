"""A network run's vessels for the recordings and the report: the 2D tree layout computed from
the topology (:func:`tree_layout`, a pure function) and the per-vessel series of a simulation
folder (:func:`load_network`: ``summary.json``'s ``network`` section and
``vessels/<name>/probes.parquet``, or the CSV export ``probes.csv``).

The layout draws each vessel as a horizontal segment of its own length, from where its parent
ends (children to the right), the first child continuing its parent's line and every further
child below it (children below or level), one row per leaf in depth-first order. A parent's
row is its first leaf's, so two vessels share a row only along one line of descent, and there
one ends where the next begins: no two vessels overlap, and the vertical connectors from a
parent's end down to its children cross no vessel.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import MISSING, ConfigError, read_toml

__all__ = ["Segment", "tree_layout", "VesselSeries", "NetworkRun", "load_network", "load_networks", "SITES"]

#: the probe sites of a vessel, in order along it
SITES = ("inlet", "mid", "outlet")


@dataclass(frozen=True)
class Segment:
    """Where a vessel is drawn: from ``start`` to ``end`` (x along the vessel [m], y down the
    rows [m]), with the connector from its parent's end (``None`` for the root)."""

    start: tuple[float, float]
    end: tuple[float, float]
    connector: tuple[tuple[float, float], tuple[float, float]] | None


def tree_layout(
    parents: Mapping[str, str | None], lengths_m: Mapping[str, float], row_m: float | None = None
) -> dict[str, Segment]:
    """The 2D layout of a tree of vessels.

    Parameters
    ----------
    parents : mapping of str -> str or None
        Every vessel's parent (``None`` for the one root), in the order children are drawn.
    lengths_m : mapping of str -> float
        Every vessel's length [m]: its segment's length.
    row_m : float, optional
        The distance between rows [m]; by default the longest root-to-leaf path over the number
        of leaves (a roughly square drawing), or that path's tenth for a single row.

    Returns
    -------
    dict of str -> Segment
        In the order of ``parents``. ``ValueError`` if the vessels are not a tree.
    """
    roots = [n for n, p in parents.items() if p is None]
    if len(roots) != 1:
        raise ValueError(f"a tree has one root, not {roots}")
    children: dict[str, list[str]] = {n: [] for n in parents}
    for n, p in parents.items():
        if p is not None:
            if p not in children:
                raise ValueError(f"vessel {n}: unknown parent {p}")
            children[p].append(n)
    x0: dict[str, float] = {}
    order: list[str] = []
    stack = [(roots[0], 0.0)]
    while stack:  # depth first, children in their given order
        n, x = stack.pop()
        if n in x0:
            raise ValueError(f"vessel {n} is reached twice: not a tree")
        x0[n] = x
        order.append(n)
        stack += [(c, x + float(lengths_m[n])) for c in reversed(children[n])]
    if len(order) != len(parents):
        raise ValueError(f"vessels not reached from the root {roots[0]}: {sorted(set(parents) - set(order))}")
    leaves = [n for n in order if not children[n]]
    longest = max(x0[n] + float(lengths_m[n]) for n in leaves)
    if row_m is None:
        row_m = longest / len(leaves) if len(leaves) > 1 else longest / 10.0
    row = {n: float(i) * row_m for i, n in enumerate(leaves)}
    for n in reversed(order):  # a parent's row is its first child's
        if children[n]:
            row[n] = row[children[n][0]]
    out = {}
    for n in parents:
        p = parents[n]
        start = (x0[n], row[n])
        connector = None if p is None else ((x0[n], row[p]), start)
        out[n] = Segment(start, (x0[n] + float(lengths_m[n]), row[n]), connector)
    return out


@dataclass
class VesselSeries:
    """One vessel of a network simulation: its place in the tree and its probe series."""

    name: str
    parent: str | None
    length_m: float
    radius_m: float
    probes: dict[str, np.ndarray]

    def site(self, quantity: str, site: str) -> np.ndarray:
        """The series of ``quantity`` ("pressure" [Pa], "flow" [m³/s], "eta" [m]) at ``site``."""
        unit = {"pressure": "pa", "flow": "m3_s", "eta": "m"}[quantity]
        return self.probes[f"{quantity}_{site}_{unit}"]


@dataclass
class NetworkRun:
    """The vessels of one network simulation, in the configuration's order."""

    label: str
    time_s: np.ndarray
    period_s: float
    vessels: dict[str, VesselSeries] = field(default_factory=dict)

    def last_cycle(self) -> np.ndarray:
        """Mask of the output times of the last period (without repeating its first point)."""
        t = self.time_s
        return t > t[-1] - self.period_s + 1e-9 * max(self.period_s, 1e-300)

    def layout(self) -> dict[str, Segment]:
        return tree_layout(
            {n: v.parent for n, v in self.vessels.items()}, {n: v.length_m for n, v in self.vessels.items()}
        )


def _probes(folder: Path) -> dict[str, np.ndarray]:
    """A vessel's probes: ``probes.parquet`` (the run folder's layout), else ``probes.csv``."""
    from .tables import read_csv, read_table

    path = folder / "probes.parquet"
    if not path.is_file() and (folder / "probes.csv").is_file():
        path = folder / "probes.csv"
    try:
        return read_table(path) if path.suffix == ".parquet" else read_csv(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(path, "file", type(exc).__name__, "the probes a finished network run writes") from None


def _geometry(cfg_vessels: list[dict], name: str) -> tuple[float | None, float | None]:
    for v in cfg_vessels:
        if v.get("name") == name:
            r = v.get("radius_m")
            if r is None and "inlet_radius_m" in v:
                r = 0.5 * (v["inlet_radius_m"] + v["outlet_radius_m"])
            return v.get("length_m"), r
    return None, None


def load_network(folder: str | Path, label: str = "") -> NetworkRun | None:
    """The network of a simulation folder, or ``None`` for a single vessel (no ``network``
    section in its ``summary.json``). A network whose files are missing or damaged is a
    :class:`ConfigError` naming the file."""
    folder = Path(folder)
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    net = summary.get("network") if isinstance(summary, dict) else None
    if not isinstance(net, dict) or not isinstance(net.get("vessels"), list):
        return None
    cfg_vessels: list[dict] = []
    if (folder / "config.resolved.toml").is_file():
        vs = read_toml(folder / "config.resolved.toml", "the resolved configuration of a finished run").get("vessel")
        cfg_vessels = vs if isinstance(vs, list) else []
    period = (summary.get("periodicity") or {}).get("period_s")
    run: NetworkRun | None = None
    for entry in net["vessels"]:
        name = entry.get("name") if isinstance(entry, dict) else None
        if not isinstance(name, str):
            raise ConfigError(folder / "summary.json", "network vessels name", MISSING, "every vessel's name")
        length, radius = _geometry(cfg_vessels, name)
        length = entry.get("length_m", length)
        if "inlet_radius_m" in entry and "outlet_radius_m" in entry:
            radius = 0.5 * (entry["inlet_radius_m"] + entry["outlet_radius_m"])
        radius = entry.get("radius_m", radius)
        if length is None:
            raise ConfigError(folder / "summary.json", f"network vessel {name} length_m", MISSING, "its length")
        probes = _probes(folder / "vessels" / name)
        if "time_s" not in probes:
            raise ConfigError(folder / "vessels" / name, "probes time_s", MISSING, "the output times")
        if run is None:
            t = probes["time_s"]
            run = NetworkRun(label or folder.name, t, float(period) if period else float(t[-1] - t[0]))
        run.vessels[name] = VesselSeries(
            name, entry.get("parent"), float(length), float(radius) if radius else math.nan, probes
        )
    return run


def load_networks(run_folder: str | Path, labels) -> dict[str, NetworkRun]:
    """The network simulations among ``labels`` of an experiment folder, by label (a network's
    vessels may be listed as ``<label>/<vessel>``: the label is the part before the slash)."""
    out = {}
    for label in sorted({str(k).split("/")[0] for k in labels}):
        net = load_network(Path(run_folder) / label, label)
        if net is not None:
            out[label] = net
    return out
