"""A sweep's own report page (``DIR/report.md``, ``DIR/index.html``): the runs, their status
and, for a sampled sweep, the Sobol indices of every metric."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..atomic import atomic_file
from ..recording.text import fmt
from ..report.build import render_html, render_markdown
from .spec import SweepSpec

if TYPE_CHECKING:  # the table is built by pipeline.sweep.run, which imports pandas when it does
    import pandas as pd

__all__ = ["write_sweep_report"]


def write_sweep_report(spec: SweepSpec, table: pd.DataFrame, sensitivity: dict | None, out: Path) -> None:
    n_fail = int((table["status"] != "ok").sum())
    blocks: list[tuple] = [
        ("h1", f"Sweep {spec.path.name}"),
        ("p", f"Base: `{spec.base}` ({spec.base_kind}); method: {spec.method}; {len(table)} runs, {n_fail} failed."),
        ("p", "Varied: " + ", ".join(f"`{k}`" for k in spec.keys) + "."),
    ]
    if sensitivity:
        blocks.append(("h2", "Sensitivity (Sobol indices from a degree-2 polynomial-chaos fit)"))
        head = ["metric"] + [f"S1 {k}" for k in spec.keys] + [f"ST {k}" for k in spec.keys] + ["R² of the fit"]
        rows = [
            [m] + [fmt(v) for v in s["first"]] + [fmt(v) for v in s["total"]] + [fmt(s["r2"])]
            for m, s in sorted(sensitivity.items())
        ]
        blocks.append(("table", head, rows))
    failed = table[table["status"] != "ok"]
    if len(failed):
        blocks.append(("h2", "Failed runs"))
        blocks.append(
            (
                "table",
                ["index", *spec.keys, "error"],
                [[str(r["index"]), *[fmt(r[k]) for k in spec.keys], r["error"]] for _, r in failed.iterrows()],
            )
        )
    blocks.append(("p", "All values: `results.parquet` / `results.csv` in this folder."))
    with atomic_file(out / "report.md") as fh:
        fh.write(render_markdown(blocks))
    with atomic_file(out / "index.html") as fh:
        fh.write(render_html(blocks, out))
