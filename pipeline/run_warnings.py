"""The warning lines ``pipeline run`` prints for an experiment's simulations.

Every line names the experiment and the simulation (a network's warnings name their vessel
already); a line identical to one printed before is not repeated; and the runs of a swept
family (``[simulations.sweep]``: labels ``name-0 … name-N``) that share a warning *kind*
print one line for the family with the count, the first such run's wording and where every
run's own line stays (its ``summary.json``, ``regime.outside``, and the run's ``warnings``):
an amplitude sweep that leaves the regime on purpose says so once per kind, not once per point.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

__all__ = ["warning_lines", "warning_kind", "sweep_families"]

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def warning_kind(line: str) -> str:
    """The line with its numbers replaced by ``#``: warnings of one kind differ only in them."""
    return _NUMBER.sub("#", line)


def sweep_families(labels: Iterable[str]) -> dict[str, tuple[str, int]]:
    """Each label ``name-i`` of a family of three or more consecutive indices from 0, mapped to
    (``name``, the family's size) (as the report groups them)."""
    groups: dict[str, list[int]] = {}
    for lab in labels:
        m = re.fullmatch(r"(.+)-(\d+)", lab)
        if m:
            groups.setdefault(m.group(1), []).append(int(m.group(2)))
    out = {}
    for name, idx in groups.items():
        if len(idx) >= 3 and sorted(idx) == list(range(len(idx))):
            for i in idx:
                out[f"{name}-{i}"] = (name, len(idx))
    return out


def warning_lines(experiment: str, warnings: Mapping[str, list[str]]) -> list[str]:
    """The lines to print for the ``warnings`` of each simulation label of one experiment, in
    the simulations' order (module docstring)."""
    families = sweep_families(warnings)
    out: list[str] = []
    seen: set[str] = set()
    grouped: dict[tuple[str, str], list[tuple[str, str]]] = {}
    order: list[tuple[str, str] | str] = []
    for label, lines in warnings.items():
        for w in lines:
            fam = families.get(label)
            if fam is None:
                text = f"{experiment}/{label}: {w}"
                if text not in seen:
                    seen.add(text)
                    order.append(text)
                continue
            key = (fam[0], warning_kind(w))
            if key not in grouped:
                grouped[key] = []
                order.append(key)
            grouped[key].append((label, w))
    for item in order:
        if isinstance(item, str):
            out.append(item)
            continue
        name, _ = item
        runs = grouped[item]
        labels = sorted({lab for lab, _ in runs}, key=lambda s: int(s.rsplit("-", 1)[1]))
        size = families[labels[0]][1]
        first_label, first = runs[0]
        if len(labels) == 1:
            out.append(f"{experiment}/{first_label}: {first}")
            continue
        out.append(
            f"{experiment}/{name}-0 … {name}-{size - 1}: {len(labels)} of {size} runs "
            f"({', '.join(labels)}) warn: {first} (wording of {first_label}; each run's own line in its "
            "summary.json, regime.outside)"
        )
    return out
