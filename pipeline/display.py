"""How numbers and verdicts are shown to a reader: shared by the recordings and the report."""

from __future__ import annotations

__all__ = ["fmt", "verdict", "judged_ratio", "judges_any", "verdict_colour", "simplest_first"]


def fmt(x) -> str:
    """A number for display (4 significant digits), lists elementwise, None as a dash."""
    if x is None:
        return "–"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in x) + "]"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float)):
        return f"{x:.4g}"
    return str(x)


def verdict(m: dict) -> str:
    """pass, **FAIL** (with "known gap" when the experiment file declares it), not judged."""
    if m["passed"] is False and m.get("known_gap"):
        return "**FAIL** (known gap)"
    return {True: "pass", False: "**FAIL**", None: "not judged"}[m["passed"]]


def judged_ratio(m: dict) -> float | None:
    """How far a judged metric is from its threshold, as one number ≤ 1 when it passes: the
    score over the threshold (an upper bound), the threshold over the score (a lower bound),
    or the distance from the interval's middle over its half-width (an interval). None for a
    metric shown only."""
    score, thr, comp = m.get("score"), m.get("threshold"), m.get("compare")
    if comp == "none" or score is None or thr is None:
        return None
    score = float(score)
    if comp in ("within", "ratio_within"):
        lo, hi = float(thr[0]), float(thr[1])
        return abs(score - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
    if comp == "greater_than":
        return float(thr) / score if score > 0 else float("inf")
    return abs(score) / float(thr) if float(thr) > 0 else (0.0 if score == 0 else float("inf"))


def judges_any(metrics: list[dict]) -> bool:
    """Whether any of an experiment's metrics (``metrics.json``'s ``metrics``) is judged
    against a threshold (:func:`judged_ratio`): the runs whose error panel is drawn."""
    return any(judged_ratio(m) is not None for m in metrics)


def verdict_colour(m: dict) -> str:
    """The colour of a judged metric's verdict (hex): green passes, orange fails as a declared
    known gap, red fails."""
    return "#1a7f37" if m["passed"] else ("#ff7f0e" if m.get("known_gap") else "#cf222e")


def simplest_first(labels, configurations: dict) -> list[str]:
    """The simulation labels in the order a reader meets them where only some are drawn (the
    report's network figure, the recording's pictured fields and network views): the simplest
    model first — the fewest corrections, the expansion before the free boundary — then by
    label; the bifurcation's and the carotid's zeroth order leads.

    Parameters
    ----------
    labels : iterable of str
        Simulation labels, or a network's ``<label>/<vessel>`` keys (ordered by their label's
        model, then as text).
    configurations : dict
        The resolved configuration of each simulation by label (``metrics.json``).
    """

    def key(label: str) -> tuple:
        model = (configurations.get(label.split("/")[0]) or {}).get("model") or {}
        return len(model.get("corrections") or ()), model.get("formulation", "expansion") != "expansion", label

    return sorted((str(k) for k in labels), key=key)
