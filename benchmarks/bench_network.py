"""Networks: speed and scaling of the zeroth order on a tree of vessels (not a test).

1. Cost per cell-step of the Crank–Nicolson step: one vessel through the single-vessel path
   (`Simulation`, blocked steps) and through the network path (`NetworkSimulation`), and
   synthetic trees of 8, 77 and 1000 vessels (each vessel 16 cells, 12 spectral radial nodes,
   Windkessel leaves, a Fourier inflow at the root; every daughter 0.8 of its parent's
   radius), stepping 400 steps from rest; and the periodic solve (one sparse complex solve per
   harmonic, 200 steps per period) per tree.
2. The imported ADAN56 (openBF's 77 segments, `pipeline import-openbf`) to its periodic state
   (`start = "periodic"`, two cycles): whole-process time of `pipeline simulate`.

Run: ``python benchmarks/bench_network.py``. Times on a shared machine vary by 10–30 %.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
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


def per_cell_step(n_vessels: int, steps: int = 400) -> tuple[float, float, int]:
    """(µs per cell-step of stepping, s of the periodic solve, cells) of a random tree."""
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
    return step, periodic, cells


def single_vessel(steps: int = 400, cells: int = 16) -> tuple[float, float]:
    """µs per cell-step of one vessel, single-vessel path and network path."""
    v = Vessel(0.01, 0.4, 0.001, 4e5, 0.5, reference_pressure_pa=1e4, prestress_term=False)
    inlet, outlet = FlowEnd(INFLOW, "inlet"), WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    dt = 0.005
    num = Numerics(steps * dt, cells, 12, dt, steps * dt, steps * dt, steps * dt, radial_basis="spectral")
    sim = Simulation(Problem(v, FLUID, inlet, outlet), num, ModelOptions(corrections=()))
    t0 = time.perf_counter()
    for _ in sim.advance(steps):
        pass
    one = (time.perf_counter() - t0) / (steps * cells) * 1e6
    net = NetworkSimulation(
        NetworkProblem((Segment("v", v, None, inlet=inlet, outlet=outlet),), FLUID), num, {"v": cells}
    )
    t0 = time.perf_counter()
    net.advance(steps)
    two = (time.perf_counter() - t0) / (steps * cells) * 1e6
    return one, two


def adan56() -> None:
    model = SHARED / "adan56.yaml"
    if not model.exists():
        print("ADAN56: shared/benchmarks/openbf-models/adan56.yaml not found; skipped")
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "adan56"
        subprocess.run(
            [sys.executable, "-m", "pipeline", "import-openbf", str(model), "--out", str(out)],
            check=True,
            capture_output=True,
        )
        cfg = next(out.glob("*.toml"))
        t0 = time.perf_counter()
        r = subprocess.run(
            [sys.executable, "-m", "pipeline", "simulate", str(cfg), "--out", str(Path(tmp) / "run")],
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
        print(f"ADAN56 (imported), periodic start, two cycles, whole process: {wall:.2f} s")
        print("  " + (r.stdout.strip() or r.stderr.strip()[-400:]))


def main() -> None:
    one, two = single_vessel()
    print(f"one vessel, 16 cells x 12 nodes: {one:.2f} us/cell-step (single-vessel path), {two:.2f} (network path)")
    for cells in (256, 1024):
        one, two = single_vessel(cells=cells)
        print(
            f"one vessel, {cells} cells x 12 nodes: {one:.3f} us/cell-step (single path), {two:.3f} (network)"
        )
    for n in (1, 8, 77, 1000):
        step, periodic, cells = per_cell_step(n)
        print(
            f"tree of {n:4d} vessels ({cells:5d} cells): {step:.3f} us/cell-step, "
            f"periodic solve {periodic:.2f} s (200 steps/period)"
        )
    adan56()


if __name__ == "__main__":
    main()
