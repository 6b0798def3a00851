"""A network configuration end to end: ``[network]`` and ``[[vessel]]`` read into the model's
objects, the per-vessel outputs (``vessels/<name>/``), summary.json's network description, the
resolved configuration that reruns to the same numbers, and ``res.vessels[name].probes`` from
Python. The network is the synthetic one of the bad-input corpus."""

from __future__ import annotations

import json

import numpy as np
from test_bad_input import NETWORK

from pipeline import cli
from pipeline.config import load_any_config
from pipeline.model.observe import PROBE_COLUMNS
from pipeline.runs import simulate
from pipeline.tables import read_table


def test_a_network_configuration_runs_and_writes_every_vessel(tmp_path, capsys):
    cfg = tmp_path / "net.toml"
    cfg.write_text(
        NETWORK.replace(
            'name = "left"\nparent = "aorta"\nradius_m = 0.006',
            'name = "left"\nparent = "aorta"\ninlet_radius_m = 0.006\noutlet_radius_m = 0.005',
        )
    )
    loaded = load_any_config(cfg)
    assert loaded.problem.names == ("aorta", "left", "right")
    assert loaded.problem.segments[1].radius_out_m == 0.005
    assert loaded.cells == {"aorta": 4, "left": 4, "right": 4}
    out = tmp_path / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet", "--csv"]) == 0
    assert (out / "vessels" / "left" / "probes.csv").exists()
    for name in ("aorta", "left", "right"):
        probes = read_table(out / "vessels" / name / "probes.parquet")
        assert list(probes)[: len(PROBE_COLUMNS)] == list(PROBE_COLUMNS)
        assert list(probes)[-2:] == ["eta_inlet_m", "eta_outlet_m"]
        assert (out / "vessels" / name / "profiles_mid.parquet").exists() and (
            out / "vessels" / name / "fields.nc"
        ).exists()
    summary = json.loads((out / "summary.json").read_text())
    net = summary["network"]
    assert net["root"] == "aorta" and net["cells"] == 12 and net["junction"] == "pressure"
    assert [(v["name"], v["parent"]) for v in net["vessels"]] == [
        ("aorta", None),
        ("left", "aorta"),
        ("right", "aorta"),
    ]
    assert all("eta_alpha_over_r" in v["regime"] for v in net["vessels"])
    # the resolved configuration reruns to the same numbers
    _reruns_to_the_same_numbers(out, tmp_path / "again")


def test_res_vessels_gives_the_single_vessel_dataframe(tmp_path):
    cfg = tmp_path / "net.toml"
    cfg.write_text(NETWORK)
    res = simulate(cfg)
    df = res.vessels["aorta"].probes
    assert df.index.name == "time_s" and "pressure_mid_pa" in df and "eta_outlet_m" in df
    prof = res.vessels["left"].profiles
    assert list(prof.columns) == ["time_s", "r_m", "vz_m_s", "vr_m_s"]
    # the junction: one pressure, the parent's outlet flow split between the daughters
    a, left, right = (res.vessels[n].probes for n in ("aorta", "left", "right"))
    assert np.array_equal(a["pressure_outlet_pa"], left["pressure_inlet_pa"])
    q = a["flow_outlet_m3_s"].to_numpy()
    assert (
        np.abs(q - left["flow_inlet_m3_s"].to_numpy() - right["flow_inlet_m3_s"].to_numpy()).max()
        < 1e-13 * np.abs(q).max()
    )


def _free_boundary_network(tmp_path, corrections: str, tolerance: float):
    """NETWORK as the free-boundary formulation with ``corrections`` (TOML) and a periodic
    tolerance, written to ``tmp_path/net.toml``."""
    cfg = tmp_path / "net.toml"
    cfg.write_text(
        NETWORK.replace("corrections = []", f'corrections = {corrections}\nformulation = "free-boundary"').replace(
            "radial_nodes = 6", f"radial_nodes = 6\nperiodic_tolerance = {tolerance!r}"
        )
    )
    return cfg


def test_a_network_runs_the_free_boundary_from_its_configuration(tmp_path):
    cfg = _free_boundary_network(tmp_path, "[]", 1e-8)
    loaded = load_any_config(cfg)
    assert loaded.options.formulation == "free-boundary" and loaded.numerics.periodic_tolerance == 1e-8
    out = tmp_path / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["formulation"] == "free-boundary"
    shot = summary["periodicity"]["shooting"]
    assert shot["converged"] and shot["residual"] < 1e-8
    assert summary["verification"]["junction_mass_balance"] < 1e-12
    # the resolved configuration keeps the formulation and the tolerance, and reruns to the same numbers
    _reruns_to_the_same_numbers(out, tmp_path / "again")


def _reruns_to_the_same_numbers(out, again) -> None:
    """The resolved configuration of a run folder reruns to the same probes in every vessel."""
    assert cli.main(["simulate", str(out / "config.resolved.toml"), "--out", str(again), "--quiet"]) == 0
    for name in ("aorta", "left", "right"):
        a = read_table(out / "vessels" / name / "probes.parquet")
        b = read_table(again / "vessels" / name / "probes.parquet")
        assert all(np.array_equal(a[c], b[c]) for c in a)


def test_a_networks_free_boundary_takes_its_consistent_epsilon_correction(tmp_path):
    # ["epsilon"] is the free boundary's consistent correction on the network; "epsilon-paper"
    # is refused (test_bad_input: no correction pressure, no junction law)
    cfg = _free_boundary_network(tmp_path, '["epsilon"]', 1e-6)
    loaded = load_any_config(cfg)
    assert loaded.options.formulation == "free-boundary" and loaded.options.corrections == ("epsilon",)
