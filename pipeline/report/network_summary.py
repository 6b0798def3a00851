"""A large network's tables in the report, summarised (issue 19): an experiment on ADAN56 has
77 vessels, so its parameter and regime tables run to 77 rows each. For every network
simulation of more than :data:`~pipeline.report.network_figure.TABLE_MAX` vessels the report
shows first one summary: per verification quantity the worst vessel, its value and how many
vessels meet the experiment's threshold for it (the threshold of the metric that judges the
quantity over the whole network: a vessel meets it when its own value does); the
per-vessel rows follow, collapsed (``("details", summary, blocks)``)."""

from __future__ import annotations

from ..display import fmt
from ..model.validity import regime_kind
from .network_figure import TABLE_MAX

__all__ = ["large_networks", "verification_summary", "regime_summary_row"]

#: per-vessel quantities of a network's run: (name, what it is, where it is in metrics.json,
#: the extractor of the metric that judges it over the whole network)
QUANTITIES = (
    ("periodicity", "one cycle's change (η, p, Q at mid-vessel, relative to each range)", "periodicity", "periodicity"),
    ("mass balance", "the vessel's mass balance over the last cycle (relative)", "mass_balance", None),
    ("flow-end residual", "the residual of the vessel's prescribed flow ends", "flow_end_residual", None),
)


def large_networks(doc: dict) -> list[str]:
    """The network simulations of an experiment's metrics.json with more vessels than the
    report lists one per row."""
    return [
        label
        for label, sec in doc["configurations"].items()
        if isinstance(sec.get("vessel"), list) and len(sec["vessel"]) > TABLE_MAX
    ]


def _threshold(doc: dict, label: str, extract: str) -> tuple[float, str] | None:
    """(threshold, metric id) of the metric of simulation ``label`` computed by ``extract``
    with ``compare = "less_than"``, if the experiment has one."""
    for m in doc["metrics"]:
        if m.get("extract") == extract and m.get("simulation") == label and m.get("compare") == "less_than":
            return float(m["threshold"]), m["id"]
    return None


def _per_vessel(doc: dict, label: str, key: str) -> dict[str, float]:
    if key == "periodicity":
        change = (doc.get("periodicity") or {}).get(label, {}).get("change") or {}
        return {n: float(v) for n, v in (change.get("per_vessel") or {}).items()}
    regime = (doc.get("regime") or {}).get(label) or {}
    return {n: float(r[key]) for n, r in regime.items() if isinstance(r, dict) and r.get(key) is not None}


def verification_summary(doc: dict, label: str) -> list[list[str]]:
    """Rows (quantity, what it is, worst vessel, its value, vessels meeting the threshold,
    threshold) of one network simulation: the per-vessel quantities, the junctions' mass
    balance (its worst junction from the run's verification; every junction meets the
    threshold when the worst does) and the regime guard (vessels inside the measured regime)."""
    rows = []
    n_vessels = len(doc["configurations"][label]["vessel"])
    for name, what, key, extract in QUANTITIES:
        values = _per_vessel(doc, label, key)
        if not values:
            continue
        worst = max(values, key=lambda n: abs(values[n]))
        bound = _threshold(doc, label, extract) if extract else None
        if bound is None:
            meets, limit = "– (no threshold)", "–"
        else:
            ok = sum(abs(v) < bound[0] for v in values.values())
            meets, limit = f"{ok} of {len(values)}", f"{fmt(bound[0])} (metric {bound[1]})"
        rows.append([name, what, worst, fmt(values[worst]), meets, limit])
    ver = (doc.get("verification") or {}).get(label) or {}
    if ver.get("junction_mass_balance") is not None:
        kids = {t.get("parent") for t in doc["configurations"][label]["vessel"] if t.get("parent")}
        bound = _threshold(doc, label, "junction_mass_balance")
        value = float(ver["junction_mass_balance"])
        if bound is None:
            meets, limit = "– (no threshold)", "–"
        else:
            meets = f"{len(kids)} of {len(kids)}" if value < bound[0] else f"not all {len(kids)} (the worst fails)"
            limit = f"{fmt(bound[0])} (metric {bound[1]})"
        rows.append(
            [
                "junction mass balance",
                "parent's outlet flow less its daughters' inlet flows at every output level, relative to the "
                "junction's flow (the metric's: to the root's inflow)",
                f"junction of {ver.get('worst_junction')}",
                fmt(value),
                meets,
                limit,
            ]
        )
    regime = (doc.get("regime") or {}).get(label) or {}
    if regime:
        formulation = doc["configurations"][label].get("model", {}).get("formulation")
        kinds = _regime_counts(regime, formulation or "expansion")
        inside, beyond, outside = kinds["inside"] + kinds["not-expanded"], kinds["beyond"], sorted(kinds["warned"])
        rows.append(
            [
                "regime",
                "the expansion's regime guard per vessel (δ, ε, η α/R, corrections' sizes)",
                ", ".join(outside[:3]) + (" …" if len(outside) > 3 else "") if outside else "–",
                "–",
                f"{len(inside)} of {n_vessels} inside" + (f", {len(beyond)} beyond the judged ε" if beyond else ""),
                "the guard's measured limits",
            ]
        )
    return rows


def _regime_counts(reg: dict, formulation: str) -> dict[str, list[str]]:
    """The vessels of each of :func:`pipeline.model.validity.regime_kind`'s answers: "inside"
    the measured regime, "beyond" the ε at which the expansion was judged (no limit of the
    guard exceeded), "warned", and a free boundary's "not-expanded"."""
    out: dict[str, list[str]] = {"inside": [], "beyond": [], "warned": [], "not-expanded": []}
    for name, r in reg.items():
        if isinstance(r, dict):
            out[regime_kind(r, formulation)].append(name)
    return out


def _regime_text(reg: dict, formulation: str, n: int) -> str:
    kinds = _regime_counts(reg, formulation)
    if kinds["not-expanded"]:
        text = (
            f"{len(kinds['not-expanded'])} of {n} vessels not expanded (free boundary), no limit of the guard exceeded"
        )
    else:
        text = f"{len(kinds['inside'])} of {n} vessels inside the measured regime"
    if kinds["beyond"]:
        beyond = len(kinds["beyond"])
        text += f", {beyond} with no limit exceeded but ε = R/L beyond the largest judged (no measured regime)"
    if kinds["warned"]:
        text += f", {len(kinds['warned'])} warned"
    return text


def regime_summary_row(label: str, reg: dict, formulation: str = "expansion") -> list[str]:
    """One row of the regime table for a whole network (its vessels' ``reg``): the largest
    value of each column and the vessel it is in, and how many vessels are inside the measured
    regime, beyond the ε it was judged at, and warned (:func:`_regime_counts`)."""

    def top(key: str) -> str:
        vals = {n: r[key] for n, r in reg.items() if isinstance(r, dict) and r.get(key) is not None}
        if not vals:
            return "–"
        n = max(vals, key=lambda k: abs(vals[k]))
        return f"{fmt(vals[n])} ({n})"

    return [
        f"{label} ({len(reg)} vessels, largest)",
        top("delta"),
        top("epsilon"),
        top("womersley"),
        top("eta_alpha_over_r"),
        "–",
        top("speed_ratio"),
        top("mass_balance"),
        _regime_text(reg, formulation, len(reg)),
    ]
