"""Build the validation report from the finished run folders.

The page is a list of blocks (headings, paragraphs, tables, images) rendered twice: to
Markdown (``report.md``, images as files beside it) and to HTML (``index.html``, images
inline as base64, no network needed). Everything but one marked line (the generation time)
is a function of the run folders, so two reports of the same runs are byte-identical.
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import json
import re
import shutil
from pathlib import Path

from ..atomic import atomic_directory
from ..display import fmt, judges_any, verdict
from ..model import validity
from ..run_warnings import sweep_families
from ..runfolder import load_run, read_metrics
from .figure_files import FIGURE_FILE, JUDGED_FILE, has_references, is_fresh, taken_or_drawn
from .network_figure import network_blocks
from .network_summary import large_networks, regime_summary_row, verification_summary
from .verification import verification_status

__all__ = ["write_report", "render_markdown", "render_html", "TIMESTAMP_MARK"]

TIMESTAMP_MARK = "<!-- varies: generation time -->"
#: the summary lists the roles in this order: what proves most first
ROLE_ORDER = ("validation", "consistency", "verification")


def _who(cw: dict) -> str:
    """The series a metric compared with, as a reader names it: what computed or measured it
    and who published it ("simulated: 3D fluid-structure solution, Boileau et al. 2015")."""
    what = (cw.get("model") or "").split(" (")[0]
    return f"{cw['kind']}: " + ", ".join(x for x in (what, cw.get("by")) if x)


def _data_kind(m: dict) -> str:
    cw = m.get("compared_with")
    if cw:
        kind = _who(cw)
    elif m["reference"]:
        kind = m["reference"]["kind"]
    else:
        kind = "this run alone (no external data)"
    if m.get("depends_on_reconstructed_input"):
        kind += " (input reconstructed)"
    return kind


def _reference_cell(m: dict) -> str:
    """The metric's reference: a value with its unit, or the series it was compared with."""
    ref, cw = m["reference"], m.get("compared_with")
    if ref:
        return _with_unit(ref["value"], ref["unit"])
    if cw:
        return f"{cw['file']} of {cw['dataset']}"
    return "–"


def _unit_cell(unit: str) -> str:
    return "dimensionless" if unit in ("-", "") else unit


def _why_rows(doc: dict) -> list[list[str]]:
    """Every metric of an experiment with what it measures, what it is compared with and who
    made that, its threshold and the reason, its verdict and (a known gap) why it misses."""
    rows = []
    for m in doc["metrics"]:
        ref, cw = m["reference"], m.get("compared_with")
        what = m.get("description") or m["id"]
        if m.get("notes"):
            what += " — " + "; ".join(m["notes"])
        if ref:
            against = f"{_with_unit(ref['value'], ref['unit'])} ({ref['kind']}; {ref['source']})"
        elif cw:
            against = f"{cw['file']} of {cw['dataset']} ({_who(cw)})"
        else:
            against = "none: a property of the run itself"
        if cw and ref:
            against += f"; data: {cw['file']} ({_who(cw)})"
        if m["compare"] == "none":
            thr = "shown, not judged"
        else:
            thr = f"{_thr(m)} — {m.get('threshold_reason') or 'no reason given'}"
        result = verdict(m).replace("**", "")
        if m.get("known_gap"):
            result += f" — known gap: {m['known_gap']}"
        if m.get("input_derived"):
            result += f" (consistency only: {m['input_derived']})"
        rows.append([m["id"], what, _with_unit(m["value"], m["unit"]), against, thr, result])
    return rows


def _slug(title: str, seen: dict[str, int]) -> str:
    """A stable anchor for a heading (unique on the page)."""
    base = re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"
    n = seen.get(base, 0)
    seen[base] = n + 1
    return base if n == 0 else f"{base}-{n}"


def _with_anchors(blocks: list[tuple]) -> list[tuple]:
    """Give every h2 an anchor and put a table of contents after the page's first code block."""
    seen: dict[str, int] = {}
    out, toc = [], []
    for blk in blocks:
        if blk[0] == "h2":
            anchor = _slug(blk[1], seen)
            toc.append((anchor, blk[1]))
            out.append(("h2", blk[1], anchor))
        else:
            out.append(blk)
    first_code = next((i for i, blk in enumerate(out) if blk[0] == "code"), 0)
    return out[: first_code + 1] + [("toc", toc)] + out[first_code + 1 :]


#: how each comparison reads in a table
COMPARE_WORDS = {
    "relative_error": "relative error",
    "absolute_error": "absolute error",
    "within": "inside the interval",
    "less_than": "at most",
    "greater_than": "at least",
    "ratio_within": "ratio inside",
    "none": "shown",
}


def _thr(m: dict) -> str:
    """The threshold as a reader says it: a relative error in per cent, an interval, a unit."""
    if m["compare"] == "none":
        return "–"
    thr, unit = m["threshold"], (m["threshold_unit"] or "").strip()
    if m["compare"] == "relative_error" and unit in ("-", "") and isinstance(thr, (int, float)):
        return f"≤ {100 * thr:g} %"
    if m["compare"] in ("within", "ratio_within") and isinstance(thr, list):
        return f"[{fmt(thr[0])}, {fmt(thr[1])}]" + ("" if unit in ("-", "") else f" {unit}")
    sign = {"less_than": "≤ ", "greater_than": "≥ ", "absolute_error": "≤ "}.get(m["compare"], "")
    return f"{sign}{fmt(thr)}" + ("" if unit in ("-", "") else f" {unit}")


def _with_unit(value, unit: str) -> str:
    """A number with its unit; a dimensionless one alone."""
    return fmt(value) if unit in ("-", "", None) else f"{fmt(value)} {unit}"


def _reproduce(names: list[str], shipped: list[str], runs_dir: Path, docs: dict[str, dict]) -> str:
    """The exact command that rebuilds this page: with ``--root`` when an experiment file lies
    outside this checkout (a user's project folder) and ``--runs`` when the runs folder is not
    the checkout's ``runs/``."""
    checkout = Path(__file__).resolve().parent.parent.parent
    roots = sorted(
        {
            str(Path(d["experiment_file"]).parent.parent)
            for d in docs.values()
            if d.get("experiment_file") and Path(d["experiment_file"]).is_absolute()
        }
    )
    options = "".join(f" --root {r}" for r in roots[:1])
    if Path(runs_dir).resolve() != (checkout / "runs").resolve():
        options += f" --runs {runs_dir}"
    if sorted(names) == sorted(shipped):
        if not options:
            return "make run   # = .venv/bin/pipeline run (all experiments, recordings, this report)"
        return f".venv/bin/pipeline run{options}   # all experiments, their recordings and this report"
    return f".venv/bin/pipeline run {' '.join(names)}{options}   # these experiments, their recordings and this report"


def _blocks(
    runs_dir: Path, names: list[str], img_dir: Path, verification: dict, timestamp: str, shipped: list[str]
) -> list[tuple]:
    docs = {n: read_metrics(runs_dir / n) for n in names}
    reproduce = _reproduce(names, shipped, runs_dir, docs)
    figure_no = 0
    citations: dict[str, str] = {}
    first = docs[names[0]]
    prov = first["provenance"]
    b: list[tuple] = [
        ("h1", f"Validation report — {prov['package']} {prov['version']}"),
        (
            "p",
            "The reduced viscoelastic fluid–structure model of Čanić et al., SIAM J. Appl. Math. 67(1), 2006, "
            "against the numbers the paper reports and against an independent benchmark. Every metric states what "
            "it proves (its role), what it is compared with and the kind of data that reference is (measured, "
            "reported, digitised, reconstructed, simulated by another model, or exact); metrics marked *input "
            "reconstructed* depend on boundary pressures built from reported facts, since the measured traces of "
            "the paper are not public.",
        ),
        ("raw", f"{TIMESTAMP_MARK} Generated {timestamp}"),
        (
            "p",
            f"Commit `{prov['git_commit']}` of the tool, its checkout clean: {prov['git_clean']}"
            + _untracked_note(docs)
            + ". Reproduce with:",
        ),
        ("code", reproduce),
        ("h2", "Summary"),
    ]
    by_role: dict[str, list] = {r: [] for r in ROLE_ORDER}
    for n in names:
        for m in docs[n]["metrics"]:
            by_role.setdefault(m.get("role", "consistency"), []).append(
                [
                    n,
                    m["id"],
                    fmt(m["value"]),
                    _unit_cell(m["unit"]),
                    _reference_cell(m),
                    COMPARE_WORDS.get(m["compare"], m["compare"]),
                    fmt(m["score"]),
                    _thr(m),
                    verdict(m).replace("**", ""),
                    _data_kind(m),
                ]
            )
    counts = []
    for role in ROLE_ORDER:
        rows = by_role.get(role, [])
        n_fail = sum(r[8].startswith("FAIL") for r in rows)
        n_gap = sum(r[8] == "FAIL (known gap)" for r in rows)
        n_judged = sum(r[8] != "not judged" for r in rows)
        counts.append(
            f"{len(rows)} {role} metric{'s' if len(rows) != 1 else ''} ({n_judged} judged: "
            f"{n_judged - n_fail} pass, {n_fail} over threshold, {n_gap} of them declared known gaps)"
        )
    b.append(("p", "**" + "; ".join(counts) + f"** — in {len(names)} experiment{'s' if len(names) != 1 else ''}."))
    val_data = sorted(
        {
            f"{k} ({', '.join(v['kinds'])})"
            for n in names
            if any(m.get("role") == "validation" for m in docs[n]["metrics"])
            for k, v in docs[n]["datasets"].items()
        }
    )
    b.append(
        (
            "p",
            "Roles: *validation* compares the model with an observable that was not fed into it (measured, or "
            "computed by another model); *consistency* reproduces an input, a printed calculation or a consequence "
            "of the model's own law; *verification* checks the solver or its solution against an exact property. "
            + (
                "The validation metrics rest on: " + "; ".join(val_data) + "."
                if val_data
                else "No validation metric: nothing here compares the model with an independent observable."
            ),
        )
    )
    # one row per experiment: what it asks and how its metrics came out (the tables of every
    # metric by role stand at the end, "All metrics"; each experiment's section says why)
    orow = []
    for n in names:
        ms = docs[n]["metrics"]
        cells = []
        for role in ROLE_ORDER:
            judged = [m for m in ms if m.get("role", "consistency") == role and m["passed"] is not None]
            cells.append(f"{sum(m['passed'] is True for m in judged)} / {len(judged)}" if judged else "–")
        over = [m for m in ms if m["passed"] is False]
        gaps = sum(bool(m.get("known_gap")) for m in over)
        cells.append(f"{len(over)} ({gaps} known gaps)" if over else "none")
        orow.append([docs[n]["title"]] + cells)
    b.append(("p", "**By experiment** (passed / judged, per role; each experiment's section below says why):"))
    b.append(("table", ["experiment"] + [f"{r} passed" for r in ROLE_ORDER] + ["over threshold"], orow))
    frow = []
    for n in names:
        for m in docs[n]["metrics"]:
            if m["passed"] is False:
                frow.append(
                    [
                        m["id"],
                        n,
                        m.get("role", "consistency"),
                        _with_unit(m["value"], m["unit"]),
                        f"{fmt(m['score'])} against {_thr(m)}",
                        m.get("known_gap") or "NOT DECLARED: the experiment file does not expect this miss",
                    ]
                )
    if frow:
        b.append(
            (
                "p",
                "**Every metric over its threshold, and why** (a known gap keeps its threshold; the reason is "
                "the experiment file's, checked against the run):",
            )
        )
        b.append(("table", ["metric", "experiment", "role", "value", "score", "why it misses"], frow))
    else:
        b.append(("p", "**No metric is over its threshold.**"))
    # verification
    b.append(("h2", "Verification of the solver"))
    b.append(
        (
            "p",
            "Computed when this page was built, at a small size: the latex tube of Table 4.1 driven at 1 Hz at the "
            "default resolution, started from the exact periodic (Womersley) solution, against that solution over "
            "one cycle (maximum error relative to the amplitude, at mid-tube); and observed orders of convergence "
            "from three-level refinement studies (the test suite fits them over four levels).",
        )
    )
    vrows = []
    for key, title in (
        ("exact_elastic", "elastic wall"),
        ("exact_viscoelastic", "viscoelastic wall, hC_v/R = 1e3 Pa s"),
    ):
        e = verification[key]
        vrows.append(
            [
                title,
                e["grid"],
                fmt(e["eta_mid_m"]),
                fmt(e["pressure_mid_pa"]),
                fmt(e["flow_mid_m3_s"]),
                fmt(e["vz_profile"]),
            ]
        )
    b.append(("table", ["case", "grid", "error η", "error p", "error Q", "error v_z(r)"], vrows))
    orow = []
    for scheme, orders in verification["orders"].items():
        exp = verification["expected_orders"][scheme]
        orow.append([scheme] + [f"{orders[d]:.2f} (expected {exp[d]})" for d in ("z", "r", "t")])
    b.append(("table", ["scheme", "order in z", "order in r", "order in t"], orow))
    # experiments
    for n in names:
        doc = docs[n]
        content = load_run(runs_dir / n)
        b.append(("h2", doc["title"]))
        b.append(("p", f"**Question.** {doc['question']}"))
        b.append(
            (
                "p",
                f"**Reproduces.** {doc['paper']}. Experiment file `{doc.get('experiment_file') or n + '.toml'}`.",
            )
        )
        if doc.get("inputs"):
            b.append(("p", f"**Boundary pressures (reconstructed).** {doc['inputs'].get('recipe', '')}"))
        b.append(
            (
                "p",
                "**Datasets.** "
                + (
                    "; ".join(
                        f"`{k}` [{_cite(citations, k, v['citation'])}] (kinds: {', '.join(v['kinds'])})"
                        for k, v in doc["datasets"].items()
                    )
                    or "none (a synthetic problem)"
                ),
            )
        )
        if doc.get("calibration"):
            b.append(("p", _calibration_text(doc["calibration"])))
        prow: list[list[str]] = []
        families = _families(list(doc["configurations"]))
        large = large_networks(doc)
        rows_of = []
        for label, sec in doc["configurations"].items():
            if label in families and not label.endswith("-0"):
                continue  # one row per swept family
            if isinstance(sec.get("vessel"), list):  # a network: one row per vessel
                for t in sec["vessel"]:
                    v = {
                        **t,
                        "radius_m": t.get("radius_m", t.get("inlet_radius_m")),
                        "wall_thickness_m": t.get("wall_thickness_m", t.get("inlet_wall_thickness_m")),
                    }
                    rows_of.append((f"{label}/{t['name']}", sec, v))
            else:
                rows_of.append((families.get(label, label), sec, sec["vessel"]))
        vessel_rows: dict[str, list] = {label: [] for label in large}  # a large network's, collapsed
        for label, sec, v in rows_of:
            f, num = sec["fluid"], sec["numerics"]
            net = label.split("/")[0] if "/" in label and label.split("/")[0] in vessel_rows else None
            (vessel_rows[net] if net else prow).append(
                [
                    label,
                    sec["model"].get("formulation", "expansion")
                    + (
                        ": " + ", ".join(sec["model"]["corrections"])
                        if sec["model"]["corrections"]
                        else ": zeroth order"
                    ),
                    fmt(v["radius_m"]),
                    fmt(v["length_m"]),
                    fmt(v["wall_thickness_m"]),
                    fmt(v["young_modulus_pa"]),
                    fmt(v["wall_viscosity_pa_s"]),
                    fmt(f["density_kg_m3"]),
                    fmt(f["viscosity_pa_s"]),
                    f"{num.get('axial_elements', 'per vessel')} x {num.get('radial_nodes', v.get('radial_nodes'))}, "
                    f"{fmt(num['time_step_s'])} s, "
                    f"{fmt(num['duration_s'])} s",
                ]
            )
        p_head = [
            "simulation",
            "model",
            "R [m]",
            "L [m]",
            "h [m]",
            "E [Pa]",
            "hC_v/R [Pa·s]",
            "ρ_F [kg/m³]",
            "μ_F [Pa·s]",
            "grid, Δt, duration",
        ]
        for label, rows in vessel_rows.items():  # one row per large network: the vessels' ranges
            cols = list(zip(*rows, strict=True))
            prow.append(
                [f"{label} ({len(rows)} vessels)", rows[0][1]] + [_span(cols[i]) for i in range(2, 9)] + [rows[0][9]]
            )
        if prow:
            b.append(("table", p_head, prow))
        for label, rows in vessel_rows.items():
            title = f"Parameters of each of the {len(rows)} vessels of {label}"
            b.append(("details", title, [("table", p_head, rows)]))
        regime = doc.get("regime") or {}
        if regime:
            rrow = []
            flat = {}
            vessel_regime: dict[str, list] = {label: [] for label in large}
            for label, reg in regime.items():
                if reg and all(isinstance(x, dict) for x in reg.values()):  # a network: per vessel
                    flat.update({f"{label}/{name}": r for name, r in reg.items()})
                    if label in vessel_regime:
                        formulation = doc["configurations"][label]["model"].get("formulation", "expansion")
                        rrow.append(regime_summary_row(label, reg, formulation))
                else:
                    flat[label] = reg
            for label, reg in flat.items():
                if label in families and not label.endswith("-0") and not reg.get("outside"):
                    continue
                net = label.split("/")[0] if "/" in label and label.split("/")[0] in vessel_regime else None
                (vessel_regime[net] if net else rrow).append(
                    [
                        label,
                        fmt(reg["delta"]),
                        fmt(reg["epsilon"]),
                        fmt(reg["womersley"]) if reg["womersley"] is not None else "– (inviscid)",
                        fmt(reg["eta_alpha_over_r"]) if reg["eta_alpha_over_r"] is not None else "–",
                        " / ".join(
                            f"{name} {fmt(size['largest'])}" for name, size in (reg.get("corrections") or {}).items()
                        )
                        or "–",
                        fmt(reg["speed_ratio"]) if reg.get("speed_ratio") is not None else "–",
                        fmt(reg["mass_balance"]) if reg.get("mass_balance") is not None else "–",
                        validity.regime_label(
                            reg, doc["configurations"][label.split("/")[0]]["model"].get("formulation", "expansion")
                        ),
                    ]
                )
            b.append(
                (
                    "p",
                    "**Regime of the expansion**, measured on the judged part of each run (δ = max|η|/R, ε = R/L, "
                    "α the Womersley number; limits measured against the free-boundary problem, experiment "
                    "`expansion-regime`; corrections: the largest size of each relative to the zeroth order, "
                    "warned above 3ε; U/c the flow over the wave speed; the mass balance of the total "
                    "over the last cycle, a verification at round-off)"
                    + (" — swept families show their first run and every run outside the regime." if families else "."),
                )
            )
            r_head = ["simulation", "δ", "ε", "α", "η α/R", "corrections", "U/c", "mass balance", "regime"]
            b.append(("table", r_head, rrow))
            for label, rows in vessel_regime.items():
                title = f"Regime of each of the {len(rows)} vessels of {label}"
                b.append(("details", title, [("table", r_head, rows)]))
        for label in large:
            b.append(
                (
                    "p",
                    f"**Verification of the network {label}, vessel by vessel**: the worst vessel of each quantity, "
                    "its value and how many vessels meet the threshold of the metric that judges the quantity over the "
                    "whole network (the per-vessel values are in the collapsed tables above and in the run's "
                    "summary.json).",
                )
            )
            b.append(
                (
                    "table",
                    ["quantity", "what it is", "worst vessel", "value", "vessels meeting it", "threshold"],
                    verification_summary(doc, label),
                )
            )
        b.append(("p", "**Metrics: what each measures, what it is compared with, and why its threshold.**"))
        b.append(
            (
                "table",
                ["metric", "what it measures", "value", "compared with", "threshold — why", "result — why"],
                _why_rows(doc),
            )
        )
        crow = []
        for m in doc["metrics"]:
            ref = m["reference"]
            if ref is None:
                continue
            diff = m["value"] - ref["value"]
            rel = f" ({100 * diff / ref['value']:+.1f} %)" if ref["value"] else ""
            rel = ("" if m["unit"] in ("-", "") else f" {m['unit']}") + rel
            crow.append(
                [
                    m["id"],
                    _with_unit(ref["value"], ref["unit"]),
                    ref["kind"],
                    _with_unit(m["value"], m["unit"]),
                    f"{fmt(diff)}{rel}",
                    verdict(m).replace("**", ""),
                ]
            )
        if crow:
            b.append(("p", "**Paper against reproduced.**"))
            b.append(("table", ["metric", "paper / reference", "kind", "reproduced", "difference", "result"], crow))
        png = img_dir / f"{n}.png"
        drawn = runs_dir / n / FIGURE_FILE
        # the worker of `pipeline run` drew it after the run; draw it here when it is missing
        # or older than the run's metrics
        if not is_fresh(drawn, runs_dir / n):
            from .plots import figure_for_run  # matplotlib, only where a figure must be drawn

            figure_for_run(runs_dir / n, content)
        shutil.copyfile(drawn, png)
        figure_no += 1
        if doc.get("figure") == "amplitude-sweep":
            caption = (
                "error of each expansion family against the free-boundary solution over the amplitude δ "
                "(dashed: zeroth order; solid: with the δ-correction; dotted: slopes δ and δ²)"
            )
        elif has_references(content):
            caption = "each simulation (coloured) beside the results of other models it was judged on (black, grey)"
        else:
            caption = (
                "pressures and diameter over the judged cycle, the pressure–diameter and stress–strain loops, the "
                "mid-tube profiles and η(z, t); red: the data the experiment is judged against (their kinds are in "
                "the metrics table)"
            )
        b.append(("img", f"img/{n}.png", f"Figure {figure_no}. {doc['title']}: {caption}."))
        b.append(("p", f"*Figure {figure_no}.* {caption[0].upper() + caption[1:]}."))

        def draw_judged(target: Path, content=content) -> bool:
            if not judges_any(content.metrics["metrics"]):
                return False  # nothing judged, nothing drawn: no reason to import matplotlib
            from .plots import judged_figure  # matplotlib, only where a figure must be drawn

            return judged_figure(content, target)

        if taken_or_drawn(runs_dir / n / JUDGED_FILE, runs_dir / n, img_dir / f"{n}-judged.png", draw_judged):
            figure_no += 1
            caption = (
                "every judged metric's distance from its threshold (score over threshold, log scale; the black line "
                "is the threshold): green passes, red fails, orange fails as a declared known gap"
            )
            b.append(("img", f"img/{n}-judged.png", f"Figure {figure_no}. {doc['title']}: {caption}."))
            b.append(("p", f"*Figure {figure_no}.* {caption[0].upper() + caption[1:]}."))
        net_blocks, figure_no = network_blocks(
            runs_dir / n,
            content.simulations,
            bool(doc.get("transient")),
            doc.get("configurations") or {},
            img_dir,
            n,
            figure_no,
        )
        b += net_blocks
    b.append(("h2", "All metrics"))
    b.append(
        (
            "p",
            "Every metric of every experiment, by role: its value, what it is compared with, the score and the "
            "threshold, and the kind of data the reference is.",
        )
    )
    header = ["experiment", "metric", "value", "unit", "reference", "compare", "score", "threshold", "result", "data"]
    for role in ROLE_ORDER:
        if by_role.get(role):
            b.append(("h3", f"{role.capitalize()} metrics"))
            b.append(("table", header, by_role[role]))
    if citations:
        b.append(("h2", "References"))
        b.append(("table", ["", "dataset", "citation"], [[f"[{i}]", k, c] for k, (i, c) in _numbered(citations)]))
    # provenance
    b.append(("h2", "Provenance"))
    keys = ("package", "version", "git_commit", "git_clean", "python", "numpy", "scipy", "pandas", "rerun_sdk", "mcap")
    b.append(("table", ["item", "value"], [[k, str(prov.get(k))] for k in keys]))
    crow = []
    for n in names:
        p = docs[n]["provenance"]
        for label, sha in sorted(p["configurations_sha256"].items()):
            crow.append([n, f"configuration {label}", sha])
        for ds, files in sorted(p["datasets_sha256"].items()):
            for f_, sha in sorted(files.items()):
                crow.append([n, f"dataset {ds}/{f_}", sha])
    b.append(("table", ["experiment", "input", "SHA-256"], crow))
    frow = [[n, f, st] for n in names for f, st in sorted((docs[n]["provenance"].get("files") or {}).items())]
    if frow:
        b.append(("p", "Every file the runs used, and whether git tracks it unchanged at the commit above:"))
        b.append(("table", ["experiment", "file", "git status"], frow))
    b.append(("p", "The exact command that reproduces this page:"))
    b.append(("code", reproduce))
    return b


def _calibration_text(cal: dict) -> str:
    """The calibration paragraph: the fitted values with their uncertainty, and for the paper's
    two-point calibration of section 7 its printed E and the reading closest to it."""
    text = (
        f"**Calibration.** {cal['method']}: E = {fmt(cal['vessel.young_modulus_pa'])} ± "
        f"{fmt(cal['vessel.young_modulus_pa.sigma'])} Pa"
    )
    if "vessel.wall_viscosity_pa_s" in cal:  # a fitted series: the least squares' standard errors
        text += (
            f", hC_v/R = {fmt(cal['vessel.wall_viscosity_pa_s'])} ± {fmt(cal['vessel.wall_viscosity_pa_s.sigma'])} Pa·s"
        )
    if "paper_value_pa" not in cal:
        return text + f" (standard errors of the least squares; residual {fmt(cal.get('residual_pa'))} Pa rms)."
    cc = cal.get("closest_convention", {})
    text += " (from the 0.1 mm reading resolution)"
    if cal.get("wall_law") == "deformed":
        text += f"; by the paper's linear law of (4.17) E = {fmt(cal['linear_law_young_modulus_pa'])} Pa"
    return (
        text + f"; the paper reports {fmt(cal['paper_value_pa'])} Pa. The reading of section 7 closest to the "
        f"paper's value (linear law) is {cc.get('radius')}, σ = {cc.get('poisson_ratio')}, {cc.get('prestress')}: "
        f"{fmt(cc.get('young_modulus_pa'))} Pa."
    )


def _untracked_note(docs: dict[str, dict]) -> str:
    """A warning when a file a run used is not tracked unchanged (the commit alone does not
    reproduce it)."""
    off = sorted(
        {
            f
            for d in docs.values()
            for f, st in (d["provenance"].get("files") or {}).items()
            if st != "tracked, unchanged"
        }
    )
    if not off:
        return ""
    return f"; {len(off)} file(s) the runs used are not tracked unchanged by git (see Provenance)"


def _cite(citations: dict[str, str], name: str, citation: str) -> str:
    """The reference number of a dataset's citation (each citation listed once, at the end)."""
    citations.setdefault(name, citation)
    return str(list(citations).index(name) + 1)


def _numbered(citations: dict[str, str]) -> list[tuple[str, tuple[int, str]]]:
    return [(k, (i + 1, c)) for i, (k, c) in enumerate(citations.items())]


def _families(labels: list[str]) -> dict[str, str]:
    """Swept simulation families: every label ``name-i`` of a family of three or more, mapped
    to the family's row label ``name-0 … name-N`` (:func:`~pipeline.run_warnings.sweep_families`)."""
    return {lab: f"{name}-0 … {name}-{n - 1} ({n} runs)" for lab, (name, n) in sweep_families(labels).items()}


def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: list[tuple]) -> str:
    out = []
    for blk in blocks:
        kind = blk[0]
        if kind == "h1":
            out.append(f"# {blk[1]}\n")
        elif kind == "h2":
            anchor = f'<a id="{blk[2]}"></a>\n\n' if len(blk) > 2 else ""
            out.append(f"{anchor}## {blk[1]}\n")
        elif kind == "toc":
            out.append("**Contents.** " + " · ".join(f"[{t}](#{a})" for a, t in blk[1]) + "\n")
        elif kind == "h3":
            out.append(f"### {blk[1]}\n")
        elif kind in ("p", "raw"):
            out.append(f"{blk[1]}\n")
        elif kind == "code":
            out.append(f"```\n{blk[1]}\n```\n")
        elif kind == "table":
            head, rows = blk[1], blk[2]
            lines = ["| " + " | ".join(_md_cell(h) for h in head) + " |", "|" + " --- |" * len(head)]
            lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
            out.append("\n".join(lines) + "\n")
        elif kind == "img":
            out.append(f"![{blk[2]}]({blk[1]})\n")
        elif kind == "details":  # collapsed where Markdown renders HTML (GitHub does)
            out.append(f"<details><summary>{html.escape(blk[1])}</summary>\n\n{render_markdown(blk[2])}\n</details>\n")
    return "\n".join(out)


def _inline(text: str) -> str:
    """Escape, then the inline marks the blocks use: **bold**, `code` and *emphasis*."""
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    t = re.sub(r"\*(.+?)\*", r"<em>\1</em>", t)
    return t


def _html_blocks(blocks: list[tuple], base: Path) -> list[str]:
    """The HTML of the blocks (a ``details`` block: its own blocks, collapsed)."""
    out: list[str] = []
    for blk in blocks:
        kind = blk[0]
        if kind == "h1":
            out.append(f"<h1>{html.escape(blk[1])}</h1>")
        elif kind == "h2":
            anchor = f' id="{blk[2]}"' if len(blk) > 2 else ""
            out.append(f"<h2{anchor}>{html.escape(blk[1])}</h2>")
        elif kind == "toc":
            links = "".join(f'<li><a href="#{a}">{html.escape(t)}</a></li>' for a, t in blk[1])
            out.append(f'<nav><p><strong>Contents</strong></p><ul class="toc">{links}</ul></nav>')
        elif kind == "h3":
            out.append(f"<h3>{html.escape(blk[1])}</h3>")
        elif kind == "p":
            out.append(f"<p>{_inline(blk[1])}</p>")
        elif kind == "raw":
            rest = blk[1].replace(TIMESTAMP_MARK, "").strip()
            out.append(f"{TIMESTAMP_MARK}<p><em>{html.escape(rest)}</em></p>")
        elif kind == "code":
            out.append(f"<pre><code>{html.escape(blk[1])}</code></pre>")
        elif kind == "table":
            head, rows = blk[1], blk[2]
            res_col = head.index("result") if "result" in head else -1
            out.append(
                "<table><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead><tbody>"
            )
            for r in rows:
                cells = []
                for i, c in enumerate(r):
                    cls = f' class="{c}"' if i == res_col and c in ("pass", "FAIL") else ""
                    cells.append(f"<td{cls}>{html.escape(str(c))}</td>")
                out.append("<tr>" + "".join(cells) + "</tr>")
            out.append("</tbody></table>")
        elif kind == "details":
            out.append(f"<details><summary>{html.escape(blk[1])}</summary>")
            out += _html_blocks(blk[2], base)
            out.append("</details>")
        elif kind == "img":
            data = base64.b64encode((base / blk[1]).read_bytes()).decode()
            out.append(f'<p><img alt="{html.escape(blk[2])}" src="data:image/png;base64,{data}"></p>')
    return out


def _span(values) -> str:
    """The range of a column of formatted numbers ("a – b"; one value when all agree)."""
    nums = []
    for v in values:
        try:
            nums.append(float(v))
        except (TypeError, ValueError):
            return "–"
    lo, hi = min(nums), max(nums)
    return fmt(lo) if lo == hi else f"{fmt(lo)} – {fmt(hi)}"


def render_html(blocks: list[tuple], base: Path) -> str:
    css = (
        "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0;font-size:0.85em}td,th{border:1px solid #ccc;padding:3px 6px;"
        "text-align:left}th{background:#f0f0f0}img{max-width:100%}code,pre{background:#f6f6f6}"
        "td.pass{color:#1a7f37}td.FAIL{color:#cf222e;font-weight:bold}ul.toc{columns:2;font-size:0.9em}"
    )
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        "<title>Validation report</title>",
        f"<style>{css}</style></head><body>",
    ]
    out += _html_blocks(blocks, base)
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(
    runs_dir: str | Path,
    names: list[str],
    out_dir: str | Path | None = None,
    timestamp: str | None = None,
    verification: dict | None = None,
) -> Path:
    """Write ``<runs>/report/{index.html, report.md, img/}`` for the named finished runs
    (``verification``: :func:`verification_status`, computed here when not given)."""
    runs_dir = Path(runs_dir)
    out = Path(out_dir) if out_dir is not None else runs_dir / "report"
    stamp = timestamp or dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    verification = verification if verification is not None else verification_status()
    with atomic_directory(out) as tmp:
        (tmp / "img").mkdir()
        from ..experiments import EXPERIMENTS_DIR

        shipped = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.toml"))
        blocks = _with_anchors(_blocks(runs_dir, names, tmp / "img", verification, stamp, shipped))
        (tmp / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
        (tmp / "index.html").write_text(render_html(blocks, tmp), encoding="utf-8")
        (tmp / "verification.json").write_text(json.dumps(verification, indent=2, sort_keys=True) + "\n")
    return out
