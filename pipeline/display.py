"""How numbers and verdicts are shown to a reader: shared by the recordings and the report."""

from __future__ import annotations

__all__ = ["fmt", "verdict"]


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
