"""Radial nodes per vessel on a network (issue 19): each vessel's count defaults from its own
physics (its Womersley numbers, as one vessel's), one count for all or one per vessel can be
given; the vessels with the same count share one unit basis. Checked against exact results:
the Womersley profile of every vessel of a bifurcation converges with its own nodes; mass is
conserved at the junction to round-off with differing counts (zeroth order and corrections);
the periodic start is the orbit of the scheme with differing counts; an inviscid flow (a plug,
exact on any basis) does not depend on the counts; the per-vessel outputs carry their own
radial coordinate. Every parameter set is synthetic."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from test_bad_input import NETWORK
from test_network import bifurcation, steps_conserve_the_junction
from test_network_config import _reruns_to_the_same_numbers

from pipeline import cli
from pipeline.config import load_any_config
from pipeline.errors import ConfigError
from pipeline.model import Fluid, ModelOptions, Numerics, ParameterError, Problem, ResistanceEnd
from pipeline.model.exact import NetworkPeriodicSolution
from pipeline.model.network import NetworkProblem
from pipeline.model.network_simulation import NetworkSimulation
from pipeline.model.resolution import default_numerics
from pipeline.tables import read_table

OWN = {"aorta": 14, "iliac_1": 9, "iliac_2": 11}


def _numerics(duration=0.5, dt=0.005, start="rest") -> Numerics:
    return Numerics(duration, 16, 12, dt, dt, 0.1, 0.2, start=start, radial_basis="spectral")


def _run(problem, nodes, corrections=(), start="rest", duration=0.5, solution="stepped", **options):
    sim = NetworkSimulation(
        problem,
        _numerics(duration, start=start),
        {n: 16 for n in problem.names},
        ModelOptions(corrections=corrections, **options),
        solution,
        radial_nodes=nodes,
    )
    return sim.run(), sim


def _stiff(problem: NetworkProblem) -> NetworkProblem:
    """The bifurcation with walls 10⁴ times stiffer: waves 100 times longer than the vessels,
    so the axial grid's error is far below the radial one being measured."""
    segs = tuple(
        replace(s, vessel=replace(s.vessel, young_modulus_pa=s.vessel.young_modulus_pa * 1e4))
        for s in problem.segments
    )
    return NetworkProblem(segs, problem.fluid)


def test_each_vessel_defaults_to_the_radial_nodes_of_its_own_physics(tmp_path):
    path = tmp_path / "net.toml"
    path.write_text(NETWORK.replace("radial_nodes = 6\n", ""))
    cfg = load_any_config(path)
    pr = cfg.problem
    for s in pr.segments:
        alone = Problem(s.vessel, pr.fluid, pr.root.inlet, ResistanceEnd(1.0))
        assert cfg.radial_nodes[s.name] == default_numerics(alone, cfg.numerics.duration_s).radial_nodes
    assert cfg.numerics.radial_nodes == max(cfg.radial_nodes.values())
    # the wider aorta has the larger Womersley number, so more nodes than the daughters
    assert cfg.radial_nodes["aorta"] > cfg.radial_nodes["left"] == cfg.radial_nodes["right"]
    # one count for all, and one vessel's own beside it
    path.write_text(NETWORK)
    assert set(load_any_config(path).radial_nodes.values()) == {6}
    path.write_text(NETWORK.replace('name = "left"\n', 'name = "left"\nradial_nodes = 9\n'))
    assert load_any_config(path).radial_nodes == {"aorta": 6, "left": 9, "right": 6}


@pytest.mark.parametrize(
    "value, words",
    [("2", "an integer >= 3"), ("9.5", "an integer"), ("true", "an integer"), ("999", "at most")],
)
def test_a_bad_vessel_radial_nodes_is_refused_naming_the_vessel(tmp_path, value, words):
    path = tmp_path / "net.toml"
    path.write_text(NETWORK.replace('name = "left"\n', f'name = "left"\nradial_nodes = {value}\n'))
    with pytest.raises(ConfigError, match=words) as err:
        load_any_config(path)
    assert "[[vessel]] 'left': radial_nodes" in str(err.value)


def test_the_free_boundary_takes_one_count_for_every_vessel(tmp_path):
    path = tmp_path / "net.toml"
    free = NETWORK.replace("[model]\n", '[model]\nformulation = "free-boundary"\n').replace(
        "[numerics]\n", '[numerics]\nstart = "rest"\n'
    )
    path.write_text(free.replace("radial_nodes = 6\n", ""))
    cfg = load_any_config(path)
    assert set(cfg.radial_nodes.values()) == {cfg.numerics.radial_nodes}  # the most any vessel needs
    path.write_text(free.replace('name = "left"\n', 'name = "left"\nradial_nodes = 9\n'))
    with pytest.raises(ConfigError, match="free-boundary"):
        load_any_config(path)
    from pipeline.model import make_network_simulation

    with pytest.raises(ParameterError, match="one count"):
        make_network_simulation(
            cfg.problem, cfg.numerics, cfg.cells, cfg.options, radial_nodes={"aorta": 9, "left": 6, "right": 6}
        )


def test_each_vessel_writes_its_own_radial_nodes(tmp_path):
    path = tmp_path / "net.toml"
    path.write_text(
        NETWORK.replace('name = "aorta"\n', 'name = "aorta"\nradial_nodes = 9\n').replace(
            'name = "left"\n', 'name = "left"\nradial_nodes = 5\n'
        )
    )
    out = tmp_path / "out"
    assert cli.main(["simulate", str(path), "--out", str(out), "--quiet"]) == 0
    nodes = {"aorta": 9, "left": 5, "right": 6}
    summary = json.loads((out / "summary.json").read_text())
    assert {v["name"]: v["radial_nodes"] for v in summary["network"]["vessels"]} == nodes
    assert "radial_nodes" not in summary["numerics"]  # not one count: each vessel's own
    import xarray as xr

    for name, n in nodes.items():
        with xr.open_dataset(out / "vessels" / name / "fields.nc") as ds:
            assert ds.sizes["r_m"] == n and ds["vz_m_s"].shape[1] == n
        prof = read_table(out / "vessels" / name / "profiles_mid.parquet")
        assert prof["r_m"].size == n * np.unique(prof["time_s"]).size  # n radii at every time
    assert load_any_config(out / "config.resolved.toml").radial_nodes == nodes
    _reruns_to_the_same_numbers(out, tmp_path / "again")


def test_every_vessels_womersley_profile_converges_with_its_own_nodes():
    problem = _stiff(bifurcation(20.0))
    exact = NetworkPeriodicSolution(problem)
    # the exact profile carries the exact flow (2π∫v r dr = Q; the trapezoid's error ~1e-7)
    seg, r = problem.segments[0], np.linspace(0.0, problem.segments[0].vessel.radius_m, 4001)
    e = exact.at(seg.name, 0.03, np.linspace(0.0, 1.0, 7), r)
    flow = 2.0 * np.pi * np.trapezoid(e["vz_m_s"] * r, r, axis=1)
    assert np.abs(flow - e["flow_m3_s"]).max() < 1e-6 * np.abs(e["flow_m3_s"]).max()
    errors = {n: [] for n in problem.names}
    for extra in (0, 2, 4):
        nodes = {"aorta": 7 + extra, "iliac_1": 5 + extra, "iliac_2": 6 + extra}
        res, _ = _run(problem, nodes, start="periodic", duration=1.0, solution="semi-discrete")
        for seg in problem.segments:
            v = res.vessels[seg.name]
            assert v.r_m.size == nodes[seg.name]
            e = exact.at(seg.name, seg.vessel.length_m / 2, v.time_s, v.r_m)["vz_m_s"]
            errors[seg.name].append(float(np.abs(v.vz_mid_m_s - e).max() / np.abs(e).max()))
    for name, errs in errors.items():
        # spectral in each vessel's own nodes: two more nodes divide its error by over 10
        # (measured: 7.3e-3, 1.8e-4, 1.9e-6 for iliac_1 at 5, 7, 9 nodes)
        assert errs[1] < errs[0] / 10 and errs[2] < errs[1] / 10, (name, errs)
        assert errs[-1] < 1e-5, (name, errs)


@pytest.mark.parametrize("corrections", [(), ("delta", "epsilon")])
def test_mass_is_conserved_at_the_junction_with_differing_nodes(corrections):
    problem = bifurcation(20.0)
    res, sim = _run(problem, OWN, corrections)
    a, i1, i2 = (res.vessels[n].probes for n in problem.names)
    scale = np.abs(a["flow_outlet_m3_s"]).max()
    assert np.abs(a["flow_outlet_m3_s"] - i1["flow_inlet_m3_s"] - i2["flow_inlet_m3_s"]).max() < 1e-12 * scale
    assert res.verification["junction_mass_balance"] < 1e-12
    assert abs(res.verification["mass_balance"]) < 1e-9
    # and over every step (the parent's and daughters' cells in different radial bases)
    steps_conserve_the_junction(sim, 8, scale)


@pytest.mark.parametrize("corrections", [(), ("delta", "epsilon")])
def test_the_periodic_start_is_the_orbit_with_differing_nodes(corrections):
    # the options and bound of test_network_corrections' one-count case (measured here: 2.8e-10
    # for the zeroth order, 5.4e-10 with both corrections; 12 nodes everywhere: 1.2e-10, 3.4e-10)
    res, _ = _run(
        bifurcation(20.0), OWN, corrections, "periodic", 2.0, pressure_law="linear", epsilon_boundary="total"
    )
    assert res.periodicity["change"]["max"] < 2e-9


def test_a_plug_flow_does_not_depend_on_the_vessels_nodes():
    # an inviscid fluid moves as a plug, exact on any radial basis: differing counts (three
    # groups, padded modes) give the one-count run to round-off
    problem = bifurcation(20.0)
    plug = NetworkProblem(problem.segments, Fluid(1060.0, 0.0))
    one, _ = _run(plug, {n: 3 for n in plug.names})
    many, _ = _run(plug, {"aorta": 7, "iliac_1": 3, "iliac_2": 5})
    for name in plug.names:
        for c, x in one.vessels[name].probes.items():
            y = many.vessels[name].probes[c]
            assert np.abs(y - x).max() <= 1e-11 * max(np.abs(x).max(), 1e-300), (name, c)


def test_one_count_per_vessel_is_one_count_for_all():
    problem = bifurcation(20.0)
    a, _ = _run(problem, None, ("delta",), start="periodic")
    b, _ = _run(problem, {n: 12 for n in problem.names}, ("delta",), start="periodic")
    for name in problem.names:
        for c, x in a.vessels[name].probes.items():
            assert np.array_equal(x, b.vessels[name].probes[c]), (name, c)
        assert np.array_equal(a.vessels[name].vz_field_m_s, b.vessels[name].vz_field_m_s)


@pytest.mark.parametrize(
    "corrections, solution", [((), "semi-discrete"), ((), "stepped"), (("delta", "epsilon"), "stepped")]
)
def test_the_fields_at_the_mid_node_are_the_mid_profiles_with_differing_nodes(corrections, solution):
    # two paths to the same numbers (every cell's fields, the mid cells' profiles), each per
    # radial group: at the field times, v_z of the two mid cells averaged and v_r at the mid node
    # (measured: v_z 4e-16, v_r 3e-13 semi-discrete (its mid profiles from their harmonics), 9e-16 stepped)
    res, _ = _run(bifurcation(20.0), OWN, corrections, "periodic", 0.5, solution)
    for name, v in res.vessels.items():
        k = v.cells
        at = np.searchsorted(v.time_s, v.field_time_s)
        assert np.abs(v.time_s[at] - v.field_time_s).max() < 1e-12 and v.field_time_s.size > 1
        vz = 0.5 * (v.vz_field_m_s[:, :, k // 2 - 1] + v.vz_field_m_s[:, :, k // 2])
        assert vz.shape[1] == OWN[name]
        assert np.abs(vz - v.vz_mid_m_s[at]).max() < 1e-12 * np.abs(v.vz_mid_m_s).max(), name
        vr = v.vr_field_m_s[:, :, k // 2]
        assert np.abs(vr - v.vr_mid_m_s[at]).max() < 1e-11 * np.abs(v.vr_mid_m_s).max(), name
