"""Markdown summaries of a run's metrics and provenance (recordings and report share them)."""

from __future__ import annotations

from ..display import fmt, verdict

__all__ = ["metrics_markdown", "provenance_markdown", "verdict", "fmt"]


def metrics_markdown(doc: dict) -> str:
    """The metrics table of one experiment, with references, thresholds and data kinds."""
    lines = [
        f"# {doc['title']}",
        "",
        f"*{doc['question']}*  ",
        f"Reproduces: {doc['paper']}",
        "",
        "| metric | value | unit | reference | compare | score | threshold | result | data |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m in doc["metrics"]:
        ref = m["reference"]
        ref_s = f"{fmt(ref['value'])} {ref['unit']} ({ref['kind']})" if ref else "–"
        kind = ref["kind"] if ref else "simulation"
        if m.get("depends_on_reconstructed_input"):
            kind += "; input reconstructed"
        thr = f"{fmt(m['threshold'])} {m['threshold_unit'] or ''}".strip()
        lines.append(
            f"| {m['id']} | {fmt(m['value'])} | {m['unit']} | {ref_s} | {m['compare']} | {fmt(m['score'])} | {thr} | "
            f"{verdict(m)} | {kind} |"
        )
    lines += ["", "References:"]
    for m in doc["metrics"]:
        if m["reference"]:
            lines.append(f"- {m['id']}: {m['reference']['source']}")
    kinds = {name: ", ".join(d["kinds"]) for name, d in doc["datasets"].items()}
    lines += ["", "Datasets (kinds of data): " + "; ".join(f"{k} ({v})" for k, v in kinds.items())]
    if doc.get("inputs"):
        lines += ["", f"Boundary pressures: **reconstructed** — {doc['inputs'].get('recipe', '')}"]
    warned = doc.get("warnings") or {}
    if warned:
        lines += ["", "**Warnings**"]
        lines += [f"- {label}: {w}" for label, ws in sorted(warned.items()) for w in ws]
    return "\n".join(lines) + "\n"


def provenance_markdown(doc: dict, extra: dict | None = None) -> str:
    """Versions, commit, checksums of one run."""
    p = dict(doc["provenance"])
    if extra:
        p.update(extra)
    lines = ["# Provenance", ""]
    for key in (
        "package",
        "version",
        "git_commit",
        "git_clean",
        "python",
        "numpy",
        "scipy",
        "pandas",
        "rerun_sdk",
        "mcap",
    ):
        lines.append(f"- **{key}**: {p.get(key)}")
    lines += ["", "Configuration SHA-256:"]
    lines += [f"- {k}: `{v}`" for k, v in sorted(p["configurations_sha256"].items())]
    lines += ["", "Dataset files SHA-256:"]
    for name, files in sorted(p["datasets_sha256"].items()):
        lines += [f"- {name}/{f}: `{s}`" for f, s in sorted(files.items())]
    return "\n".join(lines) + "\n"
