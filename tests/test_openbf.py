"""`pipeline import-openbf`: openBF's four shipped models import into the network contract of
issue 19, the conversions agree with hand computations, one vessel's parameters survive the
round trip, and bad input is one line naming the file and key, exit 2, nothing written."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline import cli
from pipeline.config import load_config
from pipeline.openbf import (
    characteristic_impedance_pa_s_m3,
    import_openbf,
    openbf_beta,
    openbf_wall_thickness_m,
)

MODELS = Path(__file__).parent / "data" / "openbf-models"
#: model -> (vessels, leaves)
SHIPPED = {"adan56": (77, 31), "invitro_model": (37, 16), "ibif": (3, 2), "cca": (1, 1)}
VESSEL_KEYS = {"name", "parent", "length_m", "young_modulus_pa", "poisson_ratio", "wall_viscosity_pa_s"}
RADIUS = ({"radius_m"}, {"inlet_radius_m", "outlet_radius_m"})
WALL = ({"wall_thickness_m"}, {"inlet_wall_thickness_m", "outlet_wall_thickness_m"})
OUTLETS = {
    "windkessel": {
        "condition",
        "proximal_resistance_pa_s_m3",
        "compliance_m3_pa",
        "distal_resistance_pa_s_m3",
        "venous_pressure_pa",
    },
    "resistance": {"condition", "resistance_pa_s_m3", "venous_pressure_pa"},
}


def check_contract(doc: dict) -> None:
    """The configuration contract of issue 19, structurally: the sections and keys, names,
    exactly one root with the inlet, parents that exist, no cycle, an outlet on every leaf and
    on no other vessel, positive sizes."""
    assert set(doc) == {"fluid", "network", "model", "numerics", "vessel"}
    assert set(doc["fluid"]) == {"density_kg_m3", "viscosity_pa_s"}
    assert set(doc["network"]) <= {"reference_pressure_pa", "junction"}
    assert "reference_pressure_pa" in doc["network"] and doc["numerics"]["duration_s"] > 0
    vessels = doc["vessel"]
    names = [v["name"] for v in vessels]
    assert len(set(names)) == len(names) and all(re.fullmatch(r"[a-z0-9_-]+", n) for n in names)
    roots = [v for v in vessels if "parent" not in v]
    assert len(roots) == 1 and "inlet" in roots[0]
    assert roots[0]["inlet"] == {"condition": "flow", "kind": "table", "file": "inflow.csv", "periodic": True}
    children: dict[str, list[str]] = {n: [] for n in names}
    for v in vessels:
        if "parent" in v:
            assert v["parent"] in children and "inlet" not in v
            children[v["parent"]].append(v["name"])
    seen, todo = set(), [roots[0]["name"]]
    while todo:  # every vessel reached from the root once: a tree
        n = todo.pop()
        assert n not in seen
        seen.add(n)
        todo += children[n]
    assert seen == set(names)
    for v in vessels:
        keys = set(k for k in v if k not in ("inlet", "outlet"))
        assert VESSEL_KEYS - {"parent"} <= keys <= VESSEL_KEYS | RADIUS[0] | RADIUS[1] | WALL[0] | WALL[1]
        assert sum(r <= keys for r in RADIUS) == 1 and sum(w <= keys for w in WALL) == 1
        assert all(v[k] > 0 for k in keys & (RADIUS[0] | RADIUS[1] | WALL[0] | WALL[1] | {"length_m"}))
        assert ("outlet" in v) == (not children[v["name"]])
        if "outlet" in v:
            o = v["outlet"]
            assert set(o) == OUTLETS[o["condition"]]
            assert all(o[k] > 0 for k in o if k.endswith(("_pa_s_m3", "_m3_pa")))


def _import(tmp_path: Path, model: str, **kw) -> tuple[dict, Path]:
    out = tmp_path / model
    assert cli.main(["import-openbf", str(MODELS / f"{model}.yaml"), "--out", str(out), "--quiet"]) == 0
    toml = out / f"{model}.toml"
    return tomllib.loads(toml.read_text()), toml


@pytest.mark.parametrize("model", SHIPPED)
def test_each_shipped_model_imports_into_the_contract(tmp_path, model, capsys):
    doc, toml = _import(tmp_path, model)
    check_contract(doc)
    n, leaves = SHIPPED[model]
    assert len(doc["vessel"]) == n and sum("outlet" in v for v in doc["vessel"]) == leaves
    # the inflow table: every number as openBF's file writes it
    rows = (toml.parent / "inflow.csv").read_text().splitlines()
    source = (MODELS / f"{model}_inlet.dat").read_text().split()
    assert rows[0] == "time_s,flow_m3_s" and ",".join(rows[1:]).replace(",", " ").split() == source
    err = capsys.readouterr().err
    # gamma_profile is said once, never per vessel
    assert err.count("gamma_profile") == 1


def test_adan56_hand_computed_values(tmp_path):
    doc, _ = _import(tmp_path, "adan56")
    # every vessel has Pext = 10 kPa: the reference pressure; the Windkessels' Pout = 0 (absolute)
    assert doc["network"]["reference_pressure_pa"] == 10000.0
    assert {v["outlet"]["venous_pressure_pa"] for v in doc["vessel"] if "outlet" in v} == {-10000.0}
    arch = doc["vessel"][0]
    assert arch["name"] == "aortic_arch_i" and "parent" not in arch
    assert arch["inlet_radius_m"] == 0.01595 and arch["outlet_radius_m"] == 0.0129524399
    # h0 omitted: openBF's formula at Rp = 15.95 mm by hand,
    # 0.01595 (0.2802 e^(-505.3*0.01595) + 0.1324 e^(-11.14*0.01595))
    #   = 0.01595 (0.2802 * 3.16073e-4 + 0.1324 * 0.837208) = 0.01595 * 0.110935 = 1.76941e-3 m
    assert arch["inlet_wall_thickness_m"] == pytest.approx(1.76941e-3, rel=1e-5)
    # the first leaf, a three-element Windkessel as given (Pa s/m^3, m^3/Pa: openBF's SI)
    leaf = next(v for v in doc["vessel"] if "outlet" in v)
    assert leaf["outlet"]["proximal_resistance_pa_s_m3"] == 1810426462.5
    assert leaf["outlet"]["distal_resistance_pa_s_m3"] == 7241705849.9
    assert leaf["outlet"]["compliance_m3_pa"] == 3.128659004e-11
    # two cycles of T = 1 s, written at openBF's jump = 100 points a cycle (adan56.yaml's solver)
    assert doc["numerics"] == {"start": "periodic", "duration_s": 2.0, "output_interval_s": 0.01}


def test_two_element_outlet_as_openbf_source_builds_it():
    """invitro v3: R1 and Cc without R2. openBF's src/vessel.jl sets R2 = R1 - rho c0/A0 at the
    distal radius, keeping R1 proximal. By hand: Rd = 3.86 mm, h0 = 0.643363 mm (the formula),
    E = 701344.643961 Pa, rho = 1050: c0 = sqrt(2 E h0/(3 rho Rd)) = sqrt(902.38/12.159) = 8.6148
    m/s, A0 = pi Rd^2 = 4.68084e-5 m^2, rho c0/A0 = 1.93244e8 Pa s/m^3."""
    m = import_openbf(MODELS / "invitro_model.yaml")
    v3 = next(v for v in m.vessels if v["name"] == "v3")
    assert v3["outlet_wall_thickness_m"] == pytest.approx(0.643363e-3, rel=1e-5)
    z0 = 2670000000.0 - v3["outlet"]["distal_resistance_pa_s_m3"]
    assert z0 == pytest.approx(1.93244e8, rel=1e-4)
    assert v3["outlet"]["proximal_resistance_pa_s_m3"] == 2670000000.0
    assert v3["outlet"]["compliance_m3_pa"] == 1e-13  # written `1e-13`: a string to YAML 1.1
    assert any("R2 = R1 - rho c0/A0" in n for n in m.notes)
    assert m.sections["fluid"] == {"density_kg_m3": 1050.0, "viscosity_pa_s": 0.0025}


def test_round_trip_of_one_vessel(tmp_path):
    """ibif's iliac d1, written and read back: the openBF parameters are recovered, and the
    model's linear wall law (no prestress, Poisson 0.5) is openBF's tube law linearised:
    dP/dr = (4/3) E h0 / R0^2 = beta sqrt(pi) / A0, with beta = (4/3) sqrt(pi) E h0."""
    doc, _ = _import(tmp_path, "ibif")
    d1 = next(v for v in doc["vessel"] if v["name"] == "d1")
    back = {
        "L": d1["length_m"],
        "E": d1["young_modulus_pa"],
        "R0": d1["radius_m"],
        "h0": d1["wall_thickness_m"],
        "R1": d1["outlet"]["proximal_resistance_pa_s_m3"],
        "R2": d1["outlet"]["distal_resistance_pa_s_m3"],
        "Cc": d1["outlet"]["compliance_m3_pa"],
    }
    assert back == {
        "L": 8.5e-2,
        "E": 700.0e3,
        "R0": 0.5492e-2,
        "h0": 0.68e-3,
        "R1": 6.8123e7,
        "R2": 3.1013e9,
        "Cc": 3.6664e-10,
    }
    assert d1["parent"] == "parent" and d1["poisson_ratio"] == 0.5
    e, h, r = back["E"], back["h0"], back["R0"]
    stiffness = e * h / (r**2 * (1 - d1["poisson_ratio"] ** 2))  # the model's C0 without bending [Pa/m]
    beta = openbf_beta(e, h)
    assert beta == pytest.approx(4 / 3 * math.sqrt(math.pi) * 700e3 * 0.68e-3, rel=1e-15)
    assert stiffness == pytest.approx(beta * math.sqrt(math.pi) / (math.pi * r**2), rel=1e-14)
    # openBF's own pressure at a radius 1 % above R0 equals the linear law's
    a0, a = math.pi * r**2, math.pi * (1.01 * r) ** 2
    assert beta * (math.sqrt(a) - math.sqrt(a0)) / a0 == pytest.approx(stiffness * 0.01 * r, rel=1e-12)
    assert doc["model"] == {"corrections": [], "prestress_term": False, "pressure_law": "linear"}


def test_hand_computed_impedance_and_thickness():
    # ibif d1 by hand: c0 = sqrt(2*7e5*6.8e-4/(3*1060*5.492e-3)) = sqrt(952/17.46456) = 7.38307 m/s,
    # A0 = pi (5.492e-3)^2 = 9.47567e-5 m^2, rho c0/A0 = 1060*7.38307/9.47567e-5 = 8.25912e7 Pa s/m^3
    assert characteristic_impedance_pa_s_m3(1060.0, 7.0e5, 0.68e-3, 5.492e-3) == pytest.approx(8.25912e7, rel=1e-5)
    # the formula at R0 = 1 mm: 1e-3 (0.2802 e^-0.5053 + 0.1324 e^-0.01114)
    #   = 1e-3 (0.2802 * 0.603325 + 0.1324 * 0.988922) = 1e-3 (0.169052 + 0.130933)
    assert openbf_wall_thickness_m(1e-3) == pytest.approx(0.299985e-3, rel=1e-5)


BIF = """\
project_name: syn
blood: {rho: 1060.0, mu: 4.0e-3}
network:
  - {label: Root, sn: 1, tn: 2, L: 0.1, E: 4.0e5, R0: 0.01, h0: 1.0e-3}
  - {label: A, sn: 2, tn: 3, L: 0.1, E: 4.0e5, R0: 0.006, h0: 6.0e-4, OUTLET}
  - {label: B, sn: 2, tn: 4, L: 0.1, E: 4.0e5, R0: 0.006, h0: 6.0e-4, R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10}
"""
INLET = "0.0 1.0e-6\n0.5 2.0e-6\n1.0 1.0e-6\n"


def _synthetic(tmp_path: Path, outlet: str = "Rt: 0.5", yaml: str | None = None, inlet: str = INLET) -> Path:
    p = tmp_path / "syn.yaml"
    p.write_text((yaml if yaml is not None else BIF).replace("OUTLET", outlet))
    (tmp_path / "syn_inlet.dat").write_text(inlet)
    return p


def test_reflection_coefficient_and_impedance_matching(tmp_path):
    z0 = characteristic_impedance_pa_s_m3(1060.0, 4.0e5, 6.0e-4, 0.006)
    a = import_openbf(_synthetic(tmp_path, "Rt: 0.5")).vessels[1]["outlet"]
    assert a == {"condition": "resistance", "resistance_pa_s_m3": pytest.approx(3 * z0), "venous_pressure_pa": 0.0}
    m = import_openbf(_synthetic(tmp_path, "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10, inlet_impedance_matching: true"))
    o = m.vessels[1]["outlet"]
    assert o["proximal_resistance_pa_s_m3"] == pytest.approx(z0)
    assert o["distal_resistance_pa_s_m3"] == pytest.approx(1.1e9 - z0)
    r = import_openbf(_synthetic(tmp_path, "R1: 2.0e9")).vessels[1]["outlet"]
    assert r == {"condition": "resistance", "resistance_pa_s_m3": 2.0e9, "venous_pressure_pa": 0.0}
    # Pext 1 kPa everywhere, Pout 0 absolute: the venous pressure is -1 kPa relative
    text = BIF.replace("OUTLET", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10").replace("h0:", "Pext: 1000.0, h0:")
    m = import_openbf(_synthetic(tmp_path, yaml=text))
    assert m.sections["network"]["reference_pressure_pa"] == 1000.0
    assert {v["outlet"]["venous_pressure_pa"] for v in m.vessels if "outlet" in v} == {-1000.0}
    assert [v["name"] for v in m.vessels] == ["root", "a", "b"] and m.labels["root"] == "Root"


BAD = [
    ("malformed YAML", None, "network:\n  - {label: x, sn: 1\n", "line"),
    ("missing E", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10", BIF.replace("E: 4.0e5, R0: 0.01", "R0: 0.01"), "(Root).E"),
    ("unknown outlet type", "outlet: wk4, R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10", None, "(A).outlet"),
    ("unknown key", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10, Rq: 3", None, "(A).Rq"),
    ("total reflection", "Rt: 1.0", None, "(A).Rt"),
    ("leaf without an outlet", "M: 5", None, "(A).R1"),
    ("visco-elastic wall", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10, visco-elastic: true", None, "(A).visco-elastic"),
    ("not a number", "R1: 1.0e8, R2: fast, Cc: 1.0e-10", None, "(A).R2"),
    ("negative compliance", "R1: 1.0e8, R2: 1.0e9, Cc: -1.0e-10", None, "(A).Cc"),
    ("Pext differs", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10, Pext: 5.0", None, "(A).Pext"),
    (
        "anastomosis",
        None,
        BIF.replace("OUTLET", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10").replace("tn: 4", "tn: 3"),
        "(B).tn",
    ),
    (
        "outlet on an inner vessel",
        None,
        BIF.replace("OUTLET", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10").replace("h0: 1.0e-3}", "h0: 1.0e-3, R1: 1.0}"),
        "(Root).R1",
    ),
    (
        "no inlet vessel",
        None,
        BIF.replace("OUTLET", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10").replace("sn: 1,", "sn: 7,"),
        "sn",
    ),
    (
        "not a tree: an orphan",
        None,
        BIF.replace("OUTLET", "R1: 1.0e8, R2: 1.0e9, Cc: 1.0e-10").replace("sn: 2, tn: 4", "sn: 9, tn: 4"),
        "(B).sn",
    ),
    ("unknown top-level key", None, "cycles: 3\n" + BIF.replace("OUTLET", "Rt: 0.0"), "cycles"),
    ("jump not whole", None, "solver: {jump: 2.5}\n" + BIF.replace("OUTLET", "Rt: 0.0"), "solver.jump"),
    ("jump zero", None, "solver: {jump: 0}\n" + BIF.replace("OUTLET", "Rt: 0.0"), "solver.jump"),
]


@pytest.mark.parametrize("case,outlet,yaml,key", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, case, outlet, yaml, key):
    model = _synthetic(tmp_path, outlet or "Rt: 0.0", yaml)
    out = tmp_path / "out"
    assert cli.main(["import-openbf", str(model), "--out", str(out)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert str(model) in err[0] and key in err[0], err[0]
    assert not out.exists()


@pytest.mark.parametrize(
    "inlet,key",
    [
        ("0.0 1.0e-6\n0.5 2.0e-6\n1.0 1.5e-6\n", "last row flow"),
        ("0.1 1e-6\n1.0 1e-6\n", "line 1 time"),
        ("0 1\n0 1\n", "line 2 time"),
    ],
)
def test_bad_inflow_table(tmp_path, capsys, inlet, key):
    model = _synthetic(tmp_path, inlet=inlet)
    assert cli.main(["import-openbf", str(model), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "syn_inlet.dat" in err and key in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_missing_inlet_file_names_the_key_and_inflow_option(tmp_path, capsys):
    model = _synthetic(tmp_path)
    (tmp_path / "syn_inlet.dat").unlink()
    assert cli.main(["import-openbf", str(model), "--out", str(tmp_path / "out")]) == 2
    assert "inlet_file" in capsys.readouterr().err
    elsewhere = tmp_path / "q.dat"
    elsewhere.write_text(INLET)
    assert cli.main(["import-openbf", str(model), "--out", str(tmp_path / "out"), "--inflow", str(elsewhere)]) == 0


def test_an_earlier_import_is_replaced_a_users_folder_never(tmp_path, capsys):
    model = _synthetic(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["import-openbf", str(model), "--out", str(out), "--quiet"]) == 0
    assert cli.main(["import-openbf", str(model), "--out", str(out), "--quiet"]) == 0
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "keep.txt").write_text("x")
    assert cli.main(["import-openbf", str(model), "--out", str(mine)]) == 2
    assert (mine / "keep.txt").read_text() == "x" and not (mine / "syn.toml").exists()


def test_the_one_vessel_import_loads_in_todays_single_vessel_form(tmp_path):
    """Until the network parser lands: cca's one vessel, rewritten into today's [vessel] /
    [inlet] / [outlet] form, is accepted by today's parser with the imported numbers."""
    doc, toml = _import(tmp_path, "cca")
    (v,) = doc["vessel"]
    vessel = {k: x for k, x in v.items() if k not in ("name", "inlet", "outlet")}
    vessel["reference_pressure_pa"] = doc["network"]["reference_pressure_pa"]
    lines = []
    for sec, table in {
        "vessel": vessel,
        "fluid": doc["fluid"],
        "inlet": v["inlet"],
        "outlet": v["outlet"],
        "model": doc["model"],
        "numerics": doc["numerics"],
    }.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {_toml(x)}" for k, x in table.items()]
    single = toml.parent / "single.toml"
    single.write_text("\n".join(lines) + "\n")
    cfg = load_config(single)
    assert cfg.problem.vessel.radius_m == 2.6485e-3 and cfg.problem.vessel.wall_thickness_m == 0.24e-3
    assert cfg.options.corrections == () or list(cfg.options.corrections) == []


def _toml(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return f'"{x}"'
    return repr(x)


def test_shipped_models_are_openbfs_files():
    """The copies under tests/data are the shared benchmark files, unchanged."""
    shared = Path("/work/shared/benchmarks/openbf-models")
    if not shared.is_dir():
        pytest.skip("the shared benchmark folder is not on this machine")
    for f in (
        "adan56.yaml",
        "adan56_inlet.dat",
        "invitro_model.yaml",
        "invitro_model_inlet.dat",
        "ibif.yaml",
        "cca.yaml",
    ):
        assert (MODELS / f).read_bytes() == (shared / f).read_bytes()


@pytest.mark.parametrize("model", ["ibif", "adan56"])
def test_imported_models_load_and_run(tmp_path, model):
    """The imported bifurcation (as imported: two periodic cycles) and ADAN56 (a short run from
    rest) load with the network parser and run: every vessel's probes finite, and the flow
    conserved at every junction to round-off. Skipped until the network parser is on main."""
    import pipeline
    from pipeline import config

    if not hasattr(config, "load_any_config"):
        pytest.skip("the network configuration parser (issue 19) is not in this tree yet")
    doc, toml = _import(tmp_path, model)
    if model == "adan56":  # 80 steps from rest on a coarse grid (the inflow rises from 22 ms on)
        text = toml.read_text().replace('start = "periodic"', 'start = "rest"\ntime_step_s = 0.001\nradial_nodes = 9')
        toml.write_text(text.replace("duration_s = 2.0", "duration_s = 0.08"))
    res = pipeline.simulate(config.load_any_config(toml))
    assert set(res.vessels) == {v["name"] for v in doc["vessel"]}
    children: dict[str, list[str]] = {}
    for v in doc["vessel"]:
        if "parent" in v:
            children.setdefault(v["parent"], []).append(v["name"])
    probes = {n: r.probes for n, r in res.vessels.items()}
    for p in probes.values():
        assert np.isfinite(p.to_numpy()).all()
    scale = max(float(np.abs(p["flow_inlet_m3_s"]).max()) for p in probes.values())
    for parent, kids in children.items():
        imbalance = probes[parent]["flow_outlet_m3_s"] - sum(probes[k]["flow_inlet_m3_s"] for k in kids)
        assert float(np.abs(imbalance).max()) <= 1e-12 * scale, parent


def test_the_adan56_experiment_is_the_import(tmp_path):
    """experiments/simulations/adan56-openbf/ is `pipeline import-openbf` of the shipped model,
    file for file."""
    _, toml = _import(tmp_path, "adan56")
    shipped = Path(__file__).resolve().parent.parent / "experiments" / "simulations" / "adan56-openbf"
    assert (shipped / "adan56.toml").read_text() == toml.read_text()
    assert (shipped / "inflow.csv").read_text() == (toml.parent / "inflow.csv").read_text()


@pytest.mark.parametrize("solver,points", [("", 100), ("solver: {jump: 40, Ccfl: 0.9}\n", 40)])
def test_the_output_interval_is_openbfs_jump_points_a_cycle(tmp_path, solver, points, capsys):
    """openBF writes `jump` time points a cardiac cycle (default 100): the import's output
    interval is period / jump (INLET: T = 1 s)."""
    model = _synthetic(tmp_path, "Rt: 0.0", solver + BIF.replace("OUTLET", "Rt: 0.0"))
    out = tmp_path / "out"
    assert cli.main(["import-openbf", str(model), "--out", str(out), "--quiet"]) == 0
    doc = tomllib.loads((out / "syn.toml").read_text())
    assert doc["numerics"]["output_interval_s"] == 1.0 / points
    notes = capsys.readouterr().err
    assert ("Ccfl, cycles and convergence_tolerance" in notes) == bool(solver)
