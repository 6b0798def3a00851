"""Networks: speed and scaling of the zeroth order on a tree of vessels (not a test).

1. Cost per cell-step of the Crank–Nicolson step: one vessel through the single-vessel path
   (`Simulation`, blocked steps) and through the network path (`NetworkSimulation`), and
   synthetic trees of 8, 77 and 1000 vessels (each vessel 16 cells, 12 spectral radial nodes,
   Windkessel leaves, a Fourier inflow at the root; every daughter 0.8 of its parent's
   radius), stepping 400 steps from rest; and the periodic solve (one sparse complex solve per
   harmonic, 200 steps per period) per tree, and the semi-discrete periodic solution's
   harmonics (`network_orbit.NetworkOrbit`, the inflow's two harmonics).
2. The imported ADAN56 (openBF's 77 segments, `pipeline import-openbf`) to its periodic state
   (`start = "periodic"`, two cycles): whole-process wall and processor time of `pipeline
   simulate`, as imported (its default `periodic_solution = "semi-discrete"`: no steps, the
   semi-discrete periodic solution at the output times, `pipeline/model/network_orbit.py`)
   and with `periodic_solution = "stepped"`.
3. The same with the consistent ε-correction (`[model] corrections = ["epsilon"]`): the
   periodic start alone (the process's peak resident memory and time, `/usr/bin/time -v`) at
   the default resolution and at dt 1 ms with 17 radial nodes, and the whole `pipeline
   simulate` at dt 1 ms: peak memory and time, summary.json's verification (junction mass
   balance, mass balance, flow-end residual, periodicity) and the ε-correction's size
   relative to the zeroth order per vessel (the regime guard's ``largest``, warned beyond
   3 R/L). The periodic start sweeps the period in chunks (`network_periodic.PeriodSweep`): its
   memory is the per-cell series of one period, not one period of modal loads. Measured here
   (docs/model.md, "Networks"): dt 1 ms whole run 3.22 → 0.72 GB, 611 → 207 s under load;
   default resolution start refused (6.4 GB) → 0.40 GB, 348 s; dt 1 ms start alone 0.29 GB, 31 s.

4. Where ADAN56's time goes at its defaults (zeroth order), in one process: the configuration
   with its per-vessel defaults, the operator, the periodic solve, the stepped cycles, the
   observation, the files (``--stages``, also part of the whole run).
5. With ``--accuracy``: the default time step's error against the semi-discrete periodic
   solution (exact in time; at the default cut and one ten times finer), and ADAN56's error
   against a 0.25 ms, 30-node reference for other time steps and radial nodes (each vessel's
   mid P, Q, η and axis velocity over the judged cycle, the largest over the vessels, relative
   to the probe's range): what a coarser default would cost. Several minutes.

Run: ``python benchmarks/bench_network.py`` (``--scaling``, ``--whole``, ``--epsilon-only``,
``--stages``, ``--accuracy``: items 1, 2, 3, 4, 5 alone). Times on a shared machine vary by 10–30 %, and by much more
under load: docs/model.md gives the figures with the load they were measured at.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.model import (  # noqa: E402
    FlowEnd,
    Fluid,
    FourierPressure,
    ModelOptions,
    NetworkProblem,
    NetworkSimulation,
    Numerics,
    Problem,
    Segment,
    Simulation,
    Vessel,
    WindkesselEnd,
)

SHARED = ROOT.parent / "shared" / "benchmarks" / "openbf-models"
FLUID = Fluid(1060.0, 4e-3)
INFLOW = FourierPressure(1.0, 1e-4, (-5e-5, 2e-5), (3e-5,))


def tree(n: int, seed: int = 1) -> NetworkProblem:
    """A random tree of n vessels: each new vessel is a daughter of a random vessel with
    fewer than two daughters."""
    rng = np.random.default_rng(seed)
    names = ["v0"]
    radius = {"v0": 0.01}
    kids: dict[str, list[str]] = {"v0": []}
    parent = {"v0": None}
    for i in range(1, n):
        open_ = [v for v in names if len(kids[v]) < 2]
        p = open_[int(rng.integers(len(open_)))]
        name = f"v{i}"
        names.append(name)
        kids[name], kids[p] = [], kids[p] + [name]
        parent[name] = p
        radius[name] = 0.8 * radius[p]
    segs = []
    for name in names:
        r = radius[name]
        v = Vessel(r, 40 * r, 0.1 * r, 4e5, 0.5, reference_pressure_pa=1e4, prestress_term=False)
        leaf = not kids[name]
        segs.append(
            Segment(
                name,
                v,
                parent[name],
                inlet=FlowEnd(INFLOW, "inlet") if parent[name] is None else None,
                outlet=WindkesselEnd(1e8 / r, 1e-12 * r * 1e3, 1e9 / r * 1e-2, side="outlet") if leaf else None,
            )
        )
    return NetworkProblem(tuple(segs), FLUID)


def per_cell_step(n_vessels: int, steps: int = 400) -> tuple[float, float, float, int]:
    """(µs per cell-step of stepping, s of the discrete periodic solve, s of the semi-discrete
    periodic solution's harmonics, cells) of a random tree."""
    pr = tree(n_vessels)
    dt = 0.005
    num = Numerics(steps * dt, 16, 12, dt, steps * dt, steps * dt, steps * dt, radial_basis="spectral")
    sim = NetworkSimulation(pr, num, {n: 16 for n in pr.names})
    cells = sim.op.num.n_cells
    t0 = time.perf_counter()
    sim.advance(steps)
    step = (time.perf_counter() - t0) / (steps * cells) * 1e6
    t0 = time.perf_counter()
    sim.start_periodic()
    periodic = time.perf_counter() - t0
    from pipeline.model.network_orbit import NetworkOrbit

    t0 = time.perf_counter()
    NetworkOrbit(sim.op, 1.0)
    orbit = time.perf_counter() - t0
    return step, periodic, orbit, cells


def single_vessel(steps: int = 400, cells: int = 16, repeats: int = 5) -> tuple[float, float, float]:
    """µs per cell-step of one vessel, single-vessel path and network path, and their ratio:
    ``repeats`` pairs, the two paths in turn (a shared machine's speed drifts), processor time
    of this process; the medians of the pairs."""
    v = Vessel(0.01, 0.4, 0.001, 4e5, 0.5, reference_pressure_pa=1e4, prestress_term=False)
    inlet, outlet = FlowEnd(INFLOW, "inlet"), WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    dt = 0.005
    num = Numerics(steps * dt, cells, 12, dt, steps * dt, steps * dt, steps * dt, radial_basis="spectral")
    ones, nets = [], []
    for _ in range(repeats):
        sim = Simulation(Problem(v, FLUID, inlet, outlet), num, ModelOptions(corrections=()))
        t0 = time.process_time()
        for _ in sim.advance(steps):
            pass
        ones.append((time.process_time() - t0) / (steps * cells) * 1e6)
        net = NetworkSimulation(
            NetworkProblem((Segment("v", v, None, inlet=inlet, outlet=outlet),), FLUID), num, {"v": cells}
        )
        t0 = time.process_time()
        net.advance(steps)
        nets.append((time.process_time() - t0) / (steps * cells) * 1e6)
    ratio = float(np.median(np.array(nets) / np.array(ones)))
    return float(np.median(ones)), float(np.median(nets)), ratio


def _import_adan56(tmp: str) -> Path:
    """The configuration `pipeline import-openbf` writes for ADAN56 under ``tmp``."""
    out = Path(tmp) / "adan56"
    subprocess.run(
        [sys.executable, "-m", "pipeline", "import-openbf", str(SHARED / "adan56.yaml"), "--out", str(out)],
        check=True,
        capture_output=True,
    )
    return next(out.glob("*.toml"))


def adan56(repeats: int = 3) -> None:
    """The imported ADAN56 to its periodic state, two cycles: the whole `pipeline simulate`
    process, as imported (``periodic_solution`` "semi-discrete", the default) and stepped, with its
    processor time and the machine's load beside the wall time (on a shared machine the wall
    stretches with the others' load; the processor time much less): the median of ``repeats``
    runs after one warm-up, with the package's bytecode cached as an installed package has it
    (in a temporary cache, whatever PYTHONDONTWRITEBYTECODE the shell sets)."""
    import os
    import resource

    if not (SHARED / "adan56.yaml").exists():
        print("ADAN56: shared/benchmarks/openbf-models/adan56.yaml not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = _import_adan56(tmp)
        text = cfg.read_text()
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        # the import as written (the zeroth order started periodic: semi-discrete by default)
        variants = {"semi-discrete (default)": cfg, "stepped": cfg.with_name("stepped.toml")}
        variants["stepped"].write_text(text.replace("[numerics]\n", '[numerics]\nperiodic_solution = "stepped"\n', 1))
        for label, path in variants.items():
            argv = [sys.executable, "-m", "pipeline", "simulate", str(path), "--out", str(Path(tmp) / label)]
            subprocess.run(argv, capture_output=True, env=env)  # the warm-up: bytecode written
            load0 = os.getloadavg()[0]
            walls, cpus = [], []
            for _ in range(repeats):
                cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                r = subprocess.run(argv, capture_output=True, text=True, env=env)
                walls.append(time.perf_counter() - t0)
                cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpus.append((cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime))
            print(
                f"ADAN56 (imported), periodic start, two cycles, {label}, whole process (median of {repeats}): "
                f"{np.median(walls):.2f} s wall, {np.median(cpus):.2f} s processor, load {load0:.1f} -> "
                f"{os.getloadavg()[0]:.1f}"
            )
            print("  " + (r.stdout.strip() or r.stderr.strip()[-400:]))


def adan56_stages() -> None:
    """ADAN56's zeroth order at its defaults in this process, stage by stage (module docstring)."""
    from pipeline.config import load_any_config
    from pipeline.run_writer import write_network

    if not (SHARED / "adan56.yaml").exists():
        print("ADAN56 stages: shared/benchmarks/openbf-models/adan56.yaml not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = _import_adan56(tmp)
        t = [time.perf_counter()]
        cfg = load_any_config(path)
        t.append(time.perf_counter())
        num = cfg.numerics
        nodes = cfg.radial_nodes  # type: ignore[union-attr]
        sim = NetworkSimulation(cfg.problem, replace(num, start="rest"), cfg.cells, cfg.options, radial_nodes=nodes)  # type: ignore[union-attr]
        t.append(time.perf_counter())
        sim.start_periodic()
        t.append(time.perf_counter())
        n_steps = num.steps(num.duration_s, "duration_s")
        sim.advance(n_steps)
        t.append(time.perf_counter())
        res = NetworkSimulation(cfg.problem, num, cfg.cells, cfg.options, radial_nodes=nodes).run()  # type: ignore[union-attr]
        t.append(time.perf_counter())
        write_network(res, cfg, Path(tmp) / "run")  # type: ignore[arg-type]
        t.append(time.perf_counter())
    cells = sum(cfg.cells.values())  # type: ignore[union-attr]
    modes = sum(cfg.cells[n] * k for n, k in nodes.items())  # type: ignore[union-attr]
    print(
        f"ADAN56 at its defaults, stage by stage: dt = {num.time_step_s * 1e3:.3f} ms ({n_steps} steps), "
        f"{cells} cells x {min(nodes.values())}-{max(nodes.values())} radial nodes (per vessel: "
        f"sum cells x nodes {modes}, against {cells * max(nodes.values())} at the most everywhere)"
    )
    stages = {
        "configuration and defaults": t[1] - t[0],
        "operator": t[2] - t[1],
        "periodic solve": t[3] - t[2],
        "stepped cycles": t[4] - t[3],
        # run() builds the operator, solves the periodic state and steps again, then observes
        "observation": max(0.0, (t[5] - t[4]) - (t[4] - t[1])),
        "files (vessels/<name>/)": t[6] - t[5],
    }
    for name, sec in stages.items():
        print(f"  {name:28s} {sec:6.2f} s")
    print(f"  stepping: {(t[4] - t[3]) / (n_steps * cells) * 1e6:.3f} us/cell-step")
    # the same with periodic_solution = "semi-discrete": no steps (wall and processor time)
    from pipeline.model.network_orbit import NetworkOrbit

    c0, w0 = time.process_time(), time.perf_counter()
    orbit = NetworkOrbit(sim.op, float(cfg.problem.period_s))  # type: ignore[union-attr, arg-type]
    c1, w1 = time.process_time(), time.perf_counter()
    NetworkSimulation(
        cfg.problem,  # type: ignore[union-attr]
        num,
        cfg.cells,  # type: ignore[union-attr]
        cfg.options,  # type: ignore[union-attr]
        periodic_solution="semi-discrete",
        radial_nodes=nodes,
    ).run()
    c2, w2 = time.process_time(), time.perf_counter()
    print(
        f"  semi-discrete: harmonics (K = {orbit.K}) {w1 - w0:.2f} s ({c1 - c0:.2f} s processor), the whole run() "
        f"(operator, harmonics, levels at the outputs, observation) {w2 - w1:.2f} s ({c2 - c1:.2f} s processor)"
    )


def adan56_accuracy() -> None:
    """Errors of coarser resolutions against a 0.25 ms, 30-node reference (module docstring)."""
    from pipeline.config import load_any_config

    if not (SHARED / "adan56.yaml").exists():
        print("ADAN56 accuracy: shared/benchmarks/openbf-models/adan56.yaml not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = load_any_config(_import_adan56(tmp))
    cols = ("pressure_mid_pa", "flow_mid_m3_s", "eta_mid_m", "vz_axis_mid_m_s")

    def run(dt: float, nr: int | None, solution: str = "stepped", out: float = 0.01):
        """Probes over the judged cycle and the seconds: nr nodes in every vessel (None: each its own)."""
        num = replace(
            cfg.numerics,
            time_step_s=dt,
            radial_nodes=nr or cfg.numerics.radial_nodes,
            output_interval_s=out,
            field_interval_s=1.0,
            field_start_s=1.0,
        )
        t0 = time.perf_counter()
        nodes = cfg.radial_nodes if nr is None else None  # type: ignore[union-attr]
        res = NetworkSimulation(cfg.problem, num, cfg.cells, cfg.options, solution, nodes).run()  # type: ignore[union-attr]
        sel = res.time_s > res.time_s[-1] - 1.0 + 1e-9
        return {n: {c: v.probes[c][sel] for c in cols} for n, v in res.vessels.items()}, time.perf_counter() - t0

    # the time error itself: the default Δt against the semi-discrete solution (exact in time)
    from pipeline.model import network_orbit

    dt0, out0 = cfg.numerics.time_step_s, cfg.numerics.output_interval_s
    stepped, _ = run(dt0, None, out=out0)
    for tail in (network_orbit.TAIL, network_orbit.TAIL / 10):
        network_orbit.TAIL = tail
        exact, el = run(dt0, None, "semi-discrete", out0)
        errs = [
            max(float(np.abs(stepped[n][c] - exact[n][c]).max() / np.ptp(exact[n][c])) for n in exact) for c in cols
        ]
        print(
            f"ADAN56 stepped at its default dt {dt0 * 1e3:.3f} ms against the semi-discrete solution (tail {tail:g}, "
            f"{el:.1f} s): P {errs[0]:.1e}, Q {errs[1]:.1e}, eta {errs[2]:.1e}, v_axis {errs[3]:.1e}"
        )
    network_orbit.TAIL *= 10
    # each vessel's own radial nodes (the default) against the most everywhere, at the default dt
    nodes = cfg.radial_nodes  # type: ignore[union-attr]
    most, el_most = run(dt0, max(nodes.values()), out=out0)
    own, el_own = run(dt0, None, out=out0)
    errs = [max(float(np.abs(own[n][c] - most[n][c]).max() / np.ptp(most[n][c])) for n in most) for c in cols]
    print(
        f"ADAN56 at its default dt, each vessel's own radial nodes ({min(nodes.values())}-{max(nodes.values())}, "
        f"{el_own:.1f} s) against {max(nodes.values())} everywhere ({el_most:.1f} s): P {errs[0]:.1e}, "
        f"Q {errs[1]:.1e}, eta {errs[2]:.1e}, v_axis {errs[3]:.1e}"
    )
    ref, el = run(0.00025, 30)
    print(
        f"ADAN56 accuracy against dt = 0.25 ms, 30 radial nodes ({el:.1f} s); its defaults: dt = "
        f"{cfg.numerics.time_step_s * 1e3:.3f} ms, {min(nodes.values())}-{max(nodes.values())} nodes per vessel"
    )
    for dt, nr in ((0.001, 30), (0.002, 30), (0.005, 30), (0.00025, 17), (0.00025, 12), (0.001, 17)):
        r, el = run(dt, nr)
        errs = [max(float(np.abs(r[n][c] - ref[n][c]).max() / np.ptp(ref[n][c])) for n in ref) for c in cols]
        print(
            f"  dt {dt * 1e3:5.2f} ms, {nr:2d} nodes ({el:5.1f} s): P {errs[0]:.1e}, Q {errs[1]:.1e}, "
            f"eta {errs[2]:.1e}, v_axis {errs[3]:.1e}"
        )


def _simulate_measured(cfg: Path, out: Path) -> dict:
    """Run `pipeline simulate` under /usr/bin/time -v: peak RSS [GB], wall [s], exit code
    and the last lines of its output."""
    r = subprocess.run(
        ["/usr/bin/time", "-v", sys.executable, "-m", "pipeline", "simulate", str(cfg), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return _time_v(r)


def _time_v(r: subprocess.CompletedProcess) -> dict:
    """Peak RSS [GB], wall [s], exit code and the last lines of a process run under
    /usr/bin/time -v."""
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", r.stderr)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", r.stderr)
    seconds = sum(float(x) * 60**i for i, x in enumerate(reversed(wall.group(1).split(":")))) if wall else None
    tail = [line for line in r.stderr.splitlines() if not line.startswith("\t")][-3:]
    return {"rss_gb": int(rss.group(1)) / 1e6 if rss else None, "wall_s": seconds, "rc": r.returncode, "tail": tail}


def _epsilon_config(cfg: Path, numerics: dict[str, float | int]) -> Path:
    """The imported configuration ``cfg`` with ["epsilon"] and the given [numerics] keys."""
    text = cfg.read_text().replace("corrections = []", 'corrections = ["epsilon"]')
    extra = "".join(f"{k} = {v}\n" for k, v in numerics.items())
    cfg.write_text(text.replace("[numerics]\n", "[numerics]\n" + extra, 1))
    return cfg


def adan56_corrected(numerics: dict[str, float | int], label: str) -> None:
    """ADAN56 with ["epsilon"] from its periodic state (module docstring, item 3)."""
    if not (SHARED / "adan56.yaml").exists() or not Path("/usr/bin/time").exists():
        print(f"ADAN56 with epsilon ({label}): adan56.yaml or /usr/bin/time not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = _epsilon_config(_import_adan56(tmp), numerics)
        m = _simulate_measured(cfg, Path(tmp) / "run")
        print(f"ADAN56 with epsilon ({label}): peak RSS {m['rss_gb']:.2f} GB, wall {m['wall_s']:.1f} s, exit {m['rc']}")
        summary = Path(tmp) / "run" / "summary.json"
        if m["rc"] != 0 or not summary.exists():
            print("  " + " / ".join(m["tail"]))
            return
        _epsilon_report(json.loads(summary.read_text()))


def _epsilon_report(doc: dict) -> None:
    """Print a corrected network run's verification and its ε-correction's sizes per vessel
    from its summary.json ``doc``."""
    ver = doc["verification"]
    keys = ("junction_mass_balance", "mass_balance", "flow_end_residual")
    print("  verification: " + ", ".join(f"{k} {ver.get(k):.3g}" for k in keys))
    print(f"  periodicity (one cycle's change, worst vessel): {doc['periodicity']['change']['max']:.3g}")
    sizes = {
        v["name"]: v["regime"]["corrections"]["epsilon"]
        for v in doc["network"]["vessels"]
        if v["regime"].get("corrections", {}).get("epsilon")
    }
    eps = {v["name"]: v["regime"]["epsilon"] for v in doc["network"]["vessels"]}
    largest = sorted(sizes, key=lambda n: sizes[n]["largest"])
    mid, worst = largest[len(largest) // 2], largest[-1]
    over = [n for n in largest if sizes[n]["largest"] > 3.0 * eps[n]]
    print(
        f"  epsilon-correction / zeroth order (largest of flow_mean, flow_oscillating, eta, profile): median "
        f"{sizes[mid]['largest']:.3g} ({mid}), smallest {sizes[largest[0]]['largest']:.3g} ({largest[0]}), worst "
        f"{sizes[worst]['largest']:.3g} ({worst}, R/L = {eps[worst]:.3g}); beyond 3 R/L in {len(over)} of "
        f"{len(sizes)} vessels"
    )
    for n in largest[-5:]:
        print(f"    {n}: " + ", ".join(f"{k} {v:.3g}" for k, v in sizes[n].items()) + f", R/L {eps[n]:.3g}")


def start_only(cfg_path: str) -> None:
    """Build the network of ``cfg_path`` (its periodic start, corrections included) and
    step it 20 steps: the phase whose memory a corrected network's start bounds."""
    from pipeline.config import load_any_config

    cfg = load_any_config(cfg_path)
    t0 = time.perf_counter()
    sim = NetworkSimulation(cfg.problem, cfg.numerics, cfg.cells, cfg.options)  # type: ignore[union-attr]
    start = time.perf_counter() - t0
    sim.advance(20)
    print(f"periodic start {start:.1f} s, {sim.op.a.size} modal unknowns, {sim.dt * 1e3:.3f} ms")


def adan56_start(numerics: dict[str, float | int], label: str) -> None:
    """ADAN56 with ["epsilon"]: the periodic start alone (a whole run at the default
    resolution takes most of an hour here), peak RSS and wall time of the process."""
    if not (SHARED / "adan56.yaml").exists() or not Path("/usr/bin/time").exists():
        print(f"ADAN56 start with epsilon ({label}): adan56.yaml or /usr/bin/time not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        cfg = _epsilon_config(_import_adan56(tmp), numerics)
        r = subprocess.run(
            ["/usr/bin/time", "-v", sys.executable, __file__, "--start-only", str(cfg)],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        m = _time_v(r)
        print(
            f"ADAN56 periodic start with epsilon ({label}): peak RSS {m['rss_gb']:.2f} GB, process "
            f"{m['wall_s']:.1f} s, exit {m['rc']}: {(r.stdout.strip() or ' / '.join(m['tail']))}"
        )


def main() -> None:
    if "--start-only" in sys.argv:
        start_only(sys.argv[sys.argv.index("--start-only") + 1])
        return
    if "--epsilon-only" in sys.argv:
        adan56_start({}, "default resolution")
        adan56_start({"time_step_s": 0.001, "radial_nodes": 17}, "dt 1 ms, 17 radial nodes")
        adan56_corrected({"time_step_s": 0.001, "radial_nodes": 17}, "dt 1 ms, 17 radial nodes")
        return
    if "--stages" in sys.argv:
        adan56_stages()
        return
    if "--whole" in sys.argv:
        adan56()
        return
    if "--scaling" in sys.argv:
        scaling()
        return
    if "--accuracy" in sys.argv:
        adan56_accuracy()
        return
    scaling()
    adan56()
    adan56_stages()
    adan56_start({}, "default resolution")
    adan56_start({"time_step_s": 0.001, "radial_nodes": 17}, "dt 1 ms, 17 radial nodes")
    adan56_corrected({"time_step_s": 0.001, "radial_nodes": 17}, "dt 1 ms, 17 radial nodes")


def scaling() -> None:
    """Item 1: the cost per cell-step against one vessel's, and the trees of 1 to 1000 vessels."""
    for cells in (16, 256, 1024):
        one, two, ratio = single_vessel(cells=cells)
        print(
            f"one vessel, {cells:4d} cells x 12 nodes: {one:.3f} us/cell-step (single path), {two:.3f} (network),"
            f" ratio {ratio:.2f} (goal <= 1.5; medians of 5 pairs, processor time)"
        )
    for n in (1, 8, 77, 1000):
        step, periodic, orbit, cells = per_cell_step(n)
        print(
            f"tree of {n:4d} vessels ({cells:5d} cells): {step:.3f} us/cell-step, "
            f"periodic solve {periodic:.2f} s (200 steps/period), semi-discrete harmonics {orbit:.3f} s"
        )


if __name__ == "__main__":
    main()
