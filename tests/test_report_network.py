"""A large network's tables in the report (pipeline/report/network_summary.py): one summary
row and the per-vessel rows collapsed; the verification summary's worst vessel and the count
of vessels meeting the metric's threshold, on a hand-made metrics document."""

from __future__ import annotations

from pathlib import Path

from pipeline.report.build import render_html, render_markdown
from pipeline.report.network_summary import large_networks, regime_summary_row, verification_summary

N = 14  # more than the report lists one per row


def _doc() -> dict:
    names = [f"v{i}" for i in range(N)]
    vessels = [{"name": n, **({"parent": names[(i - 1) // 2]} if i else {})} for i, n in enumerate(names)]
    change = {n: 1e-10 * (i + 1) for i, n in enumerate(names)}
    change["v5"] = 3e-6  # one vessel over the tolerance
    regime = {
        n: {"delta": 0.01 * i, "epsilon": 0.1, "womersley": 5.0, "eta_alpha_over_r": 0.1, "speed_ratio": 0.1,
            "mass_balance": -1e-14 * i, "flow_end_residual": 0.0, "outside": ["x"] if n == "v3" else []}
        for i, n in enumerate(names)
    }  # fmt: skip
    return {
        "configurations": {"net": {"vessel": vessels}, "one": {"vessel": {"name": "tube"}}},
        "periodicity": {"net": {"change": {"max": 3e-6, "per_vessel": change}}},
        "regime": {"net": regime},
        "verification": {"net": {"junction_mass_balance": 2e-16, "worst_junction": "v2"}},
        "metrics": [
            {"id": "per", "extract": "periodicity", "simulation": "net", "compare": "less_than", "threshold": 1e-6},
            {
                "id": "jmb",
                "extract": "junction_mass_balance",
                "simulation": "net",
                "compare": "less_than",
                "threshold": 1e-12,
            },
        ],  # fmt: skip
    }


def test_a_large_networks_verification_is_summarised_by_its_worst_vessel():
    doc = _doc()
    assert large_networks(doc) == ["net"]
    rows = {r[0]: r for r in verification_summary(doc, "net")}
    assert rows["periodicity"][2:5] == ["v5", "3e-06", f"{N - 1} of {N}"]
    assert rows["mass balance"][2] == f"v{N - 1}" and rows["mass balance"][4].startswith("–")
    parents = len({v.get("parent") for v in doc["configurations"]["net"]["vessel"]} - {None})
    assert rows["junction mass balance"][4] == f"{parents} of {parents}"
    assert rows["regime"][2] == "v3" and rows["regime"][4] == f"{N - 1} of {N} inside"
    doc["verification"]["net"]["junction_mass_balance"] = 1e-9
    assert "the worst fails" in {r[0]: r for r in verification_summary(doc, "net")}["junction mass balance"][4]
    row = regime_summary_row("net", doc["regime"]["net"])
    assert row[1] == f"0.13 (v{N - 1})" and row[-1] == f"{N - 1} of {N} vessels inside the measured regime, 1 warned"


def test_collapsed_blocks_render_in_html_and_markdown():
    blocks = [("details", "every vessel", [("table", ["a"], [["1"], ["2"]])])]
    page = render_html(blocks, Path("."))
    assert "<details><summary>every vessel</summary>" in page and page.index("<td>2</td>") < page.index("</details>")
    md = render_markdown(blocks)
    assert md.startswith("<details><summary>every vessel</summary>") and "| 2 |" in md


def test_the_shipped_adan56_report_summarises_its_77_vessels(main_job):
    """The report of `pipeline run`: ADAN56's parameter and regime tables one row each, their
    77 rows collapsed, and its verification vessel by vessel with every vessel passing."""
    html = (main_job / "report" / "index.html").read_text()
    assert "<details><summary>Parameters of each of the 77 vessels of zeroth</summary>" in html
    assert "<details><summary>Regime of each of the 77 vessels of zeroth</summary>" in html
    start = html.index("Verification of the network zeroth, vessel by vessel")
    table = html[start : html.index("</table>", start)]
    assert "<td>77 of 77</td>" in table and "<td>46 of 46</td>" in table
    # a vessel's row is inside the collapsed table, not in the summary's
    summary = html[: html.index("<details><summary>Parameters of each of the 77")]
    assert "zeroth (77 vessels)" in summary and "zeroth/aortic_arch_i" not in summary[summary.rfind("<h2") :]


def test_a_vessel_beyond_the_judged_epsilon_is_not_counted_inside_the_regime():
    """A vessel where no limit is exceeded but ε = R/L is beyond the largest the expansion was
    judged at is said so, as its own row says, not counted "inside the measured regime"."""
    doc = _doc()
    doc["regime"]["net"]["v7"]["epsilon"] = 2.3
    row = regime_summary_row("net", doc["regime"]["net"])
    assert row[-1].startswith(f"{N - 2} of {N} vessels inside the measured regime, 1 with no limit exceeded")
    assert row[-1].endswith("1 warned")
    rows = {r[0]: r for r in verification_summary(doc, "net")}
    assert rows["regime"][4] == f"{N - 2} of {N} inside, 1 beyond the judged ε"


def test_a_free_boundary_networks_vessels_are_not_expanded_not_inside_or_beyond():
    """On the free boundary a vessel within the judged ε is "not expanded", as its own row
    says: it is counted neither inside the expansion's regime nor beyond its ε."""
    doc = _doc()
    row = regime_summary_row("net", doc["regime"]["net"], "free-boundary")
    assert row[-1] == f"{N - 1} of {N} vessels not expanded (free boundary), no limit of the guard exceeded, 1 warned"


def test_one_network_figure_per_tree_drawn_from_its_simplest_model():
    """The report draws each tree once (a figure costs about half a second): the simulation
    with the fewest corrections, the expansion before the free boundary; a second tree gets
    its own figure."""
    from types import SimpleNamespace

    from pipeline.report.network_figure import pictured

    def net(*parents):
        return SimpleNamespace(vessels={f"v{i}": SimpleNamespace(parent=p) for i, p in enumerate(parents)})

    y, line = net(None, "v0", "v0"), net(None, "v0")
    nets = {"a_delta": y, "b_fb": y, "c_zeroth": y, "d_other_tree": line}
    model = {
        "a_delta": {"corrections": ["delta"], "formulation": "expansion"},
        "b_fb": {"corrections": [], "formulation": "free-boundary"},
        "c_zeroth": {"corrections": [], "formulation": "expansion"},
        "d_other_tree": {"corrections": ["epsilon"], "formulation": "expansion"},
    }
    drawn = pictured(nets, {k: {"model": m} for k, m in model.items()})
    assert drawn == {"c_zeroth": ["c_zeroth", "b_fb", "a_delta"], "d_other_tree": ["d_other_tree"]}


def test_the_simplest_model_leads_where_only_some_simulations_are_drawn():
    """The recording's pictured fields and network views and the report's network figure
    take the first simulations in this order: fewest corrections, the expansion before the
    free boundary, then by label; a network's vessel keys follow their simulation's model."""
    from pipeline.display import simplest_first

    configs = {
        "delta": {"model": {"corrections": ["delta"], "formulation": "expansion"}},
        "fb": {"model": {"corrections": [], "formulation": "free-boundary"}},
        "zeroth": {"model": {"corrections": [], "formulation": "expansion"}},
    }
    keys = ["delta/aorta", "delta/iliac", "fb/aorta", "zeroth/iliac", "zeroth/aorta"]
    assert simplest_first(keys, configs) == ["zeroth/aorta", "zeroth/iliac", "fb/aorta", "delta/aorta", "delta/iliac"]
    assert simplest_first(["b", "a"], {}) == ["a", "b"]  # nothing known of the models: by label
