"""A Foxglove layout beside the MCAP (``foxglove-layout.json``): Plot panels of the same
quantities as the Rerun blueprint, so the file opens ready in Foxglove (Layouts → Import from
file). Each panel plots the ``value`` field of every channel of its quantity: the simulations,
the measured and reported values, the results of other models and the judged numbers over
their references.

Timestamps in the MCAP are the simulated time from t = 0, which Foxglove shows as a date in
1970; the plots' x axis is set to the elapsed time, which reads as seconds of the run.
"""

from __future__ import annotations

import json

from .content import PROBES_RECORDED, RunContent
from .rerun_writer import UNITS

__all__ = ["foxglove_layout", "write_layout"]


def _plot(title: str, topics: list[tuple[str, str]]) -> dict:
    return {
        "title": title,
        "paths": [
            {"value": f"{topic}.value", "enabled": True, "timestampMethod": "receiveTime", "label": label}
            for topic, label in topics
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "top",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }


def _tree(ids: list[str], direction: str = "row"):
    """A balanced split of panels (Foxglove's mosaic tree)."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    other = "column" if direction == "row" else "row"
    return {
        "first": _tree(ids[:half], other),
        "second": _tree(ids[half:], other),
        "direction": direction,
        "splitPercentage": 100.0 * half / len(ids),
    }


def foxglove_layout(content: RunContent) -> dict:
    """The layout of one run: a Plot panel per recorded quantity (+ judged numbers)."""
    groups: dict[str, list[tuple[str, str]]] = {}
    for label in sorted(content.simulations):
        for col, qty in PROBES_RECORDED:
            if qty == "pressure_drop" and not any(m.column == "pressure_drop_pa" for m in content.measured):
                continue
            groups.setdefault(qty, []).append((f"/simulated/{label}/{col}", f"{label} {col}"))
    qty_of = dict(PROBES_RECORDED)
    for ref in content.references:
        groups.setdefault(qty_of.get(ref.column, "other"), []).append(
            (f"/measured/{ref.name}", f"{ref.name} ({ref.kind})")
        )
    for ms in content.measured:
        groups.setdefault(qty_of.get(ms.column, "other"), []).append(
            (f"/{ms.group}/{ms.name}", f"{ms.name} ({ms.kind})")
        )
    config: dict[str, dict] = {}
    ids = []
    for i, (qty, topics) in enumerate(groups.items()):
        pid = f"Plot!q{i}"
        config[pid] = _plot(f"{qty.replace('_', ' ')} [{UNITS.get(qty, '-')}]", topics)
        ids.append(pid)
    for j, row in enumerate(content.judged_rows()):
        group = "reference" if row["kind"] in ("exact", "simulated") else "measured"
        pid = f"Plot!j{j}"
        config[pid] = _plot(
            f"{row['id']} [{row['unit']}]",
            [(f"/simulated/judged/{row['id']}", "simulated"), (f"/{group}/judged/{row['id']}", row["kind"])],
        )
        ids.append(pid)
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "linkedGlobalVariables": [],
        "playbackConfig": {"speed": 1},
        "layout": _tree(ids),
    }


def write_layout(content: RunContent, path) -> None:
    """Write the layout to ``path`` (the caller renames it into place)."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(foxglove_layout(content), fh, indent=1, sort_keys=True)
        fh.write("\n")
