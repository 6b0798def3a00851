"""The free-boundary problem (4.17) on a network: its cost per cell-step against the single
vessel's free boundary, and the periodic start's cost on the aortic bifurcation (not a test).

1. One vessel (16, 64, 256 cells, 12 spectral radial nodes, a flow inlet and a Windkessel)
   stepped 200 steps from rest by ``FreeBoundary`` and by ``NetworkFreeBoundary``: µs per
   cell-step, best of three, the two interleaved.
2. Trees of 3, 8 and 77 vessels (``bench_network.tree``, 16 cells each, a small smooth inflow
   so that every wall stays in the regime), 200 steps from rest: µs per cell-step, and the
   ratio to the single vessel's free boundary of the same total cells and of 16 cells.
3. The aortic bifurcation's ``free_boundary`` simulation
   (``experiments/simulations/boileau-aortic-bifurcation.toml`` with formulation
   "free-boundary", periodic_tolerance 1e-8, its defaults): the periodic start (shooting's
   periods, linearisation steps, residual, time) and the two stepped cycles.

Run: ``python benchmarks/bench_network_free_boundary.py``. On a shared machine times vary by
10–30 %, and by much more under load: docs/model.md gives the figures with the load.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_network import FLUID, tree  # noqa: E402

from pipeline.config import load_any_config  # noqa: E402
from pipeline.model import (  # noqa: E402
    FlowEnd,
    FourierPressure,
    FreeBoundary,
    ModelOptions,
    NetworkProblem,
    Numerics,
    Problem,
    Segment,
    Vessel,
    WindkesselEnd,
)
from pipeline.model.network_free_boundary import NetworkFreeBoundary  # noqa: E402

FB = ModelOptions((), formulation="free-boundary")
#: A (1 − cos 2πt)² with A = 1e-5 m³/s: smooth from rest
INFLOW = FourierPressure(1.0, 1.5e-5, (-2e-5, 0.5e-5), ())
DT = 0.005


def _numerics(steps: int, cells: int) -> Numerics:
    t = steps * DT
    return Numerics(t, cells, 12, DT, t, t, t, start="rest", radial_basis="spectral")


#: Newton passes per step of the last simulation timed (predictor and corrector passes)
PASSES: list[float] = [0.0]


def _timed(make, steps: int) -> float:
    sim = make()
    t0 = time.perf_counter()
    sim.advance(steps) if isinstance(sim, NetworkFreeBoundary) else [None for _ in sim.advance(steps)]
    took = time.perf_counter() - t0
    PASSES[0] = sum(sim.iterations) / len(sim.iterations)
    return took


def single(cells: int, steps: int = 200) -> tuple[float, float]:
    """µs per cell-step of one vessel: FreeBoundary, NetworkFreeBoundary (best of 3, interleaved)."""
    v = Vessel(0.01, 0.4, 0.001, 4e5, 0.5, reference_pressure_pa=1e4, prestress_term=False)
    inlet, outlet = FlowEnd(INFLOW, "inlet"), WindkesselEnd(1e7, 1e-9, 1e8, side="outlet")
    num = _numerics(steps, cells)
    net = NetworkProblem((Segment("v", v, None, inlet=inlet, outlet=outlet),), FLUID)
    one, two = [], []
    for _ in range(3):
        one.append(_timed(lambda: FreeBoundary(Problem(v, FLUID, inlet, outlet), num, FB), steps))
        two.append(_timed(lambda: NetworkFreeBoundary(net, num, {"v": cells}, FB), steps))
    scale = 1e6 / (steps * cells)
    return min(one) * scale, min(two) * scale


def network(n_vessels: int, steps: int = 200) -> tuple[float, int, float]:
    """(µs per cell-step, cells, Newton passes per step) of a random tree's free boundary (best of 3)."""
    pr = tree(n_vessels)
    pr = NetworkProblem(
        tuple(replace(s, inlet=FlowEnd(INFLOW, "inlet")) if s.parent is None else s for s in pr.segments), FLUID
    )
    num = _numerics(steps, 16)
    cells = {n: 16 for n in pr.names}
    best = min(_timed(lambda: NetworkFreeBoundary(pr, num, cells, FB), steps) for _ in range(3))
    total = sum(cells.values())
    return best * 1e6 / (steps * total), total, PASSES[0]


def bifurcation() -> None:
    cfg = load_any_config(ROOT / "experiments" / "simulations" / "boileau-aortic-bifurcation.toml")
    num = replace(cfg.numerics, periodic_tolerance=1e-8)
    t0 = time.perf_counter()
    sim = NetworkFreeBoundary(cfg.problem, num, cfg.cells, replace(cfg.options, formulation="free-boundary"))
    start = time.perf_counter() - t0
    shot = sim.shooting
    assert shot is not None
    t0 = time.perf_counter()
    res = sim.run()
    run = time.perf_counter() - t0
    cells = sum(cfg.cells.values())
    print(
        f"bifurcation free boundary ({cells} cells x {num.radial_nodes} radial nodes, dt {num.time_step_s:g} s): "
        f"periodic start {start:.1f} s (shooting: {shot.periods} periods + {shot.jacobian_steps} linearisation "
        f"steps = {shot.cost_periods:.2f} periods, residual {shot.residual:.2g}); two cycles {run:.1f} s "
        f"({res.steps} steps, {run / (res.steps * cells) * 1e6:.0f} us/cell-step with the observation); "
        f"periodicity {res.periodicity['change']['max']:.2g}, "
        f"junction mass {res.verification['junction_mass_balance']:.2g}"
    )


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores shared)")
    for cells in (16, 64, 256):
        one, two = single(cells)
        ratio = two / one
        print(f"one vessel, {cells:4d} cells: FreeBoundary {one:6.1f} us/cell-step, network {two:6.1f} ({ratio:.2f}x)")
    base16 = single(16)[0]
    for n in (3, 8, 77):
        us, total, passes = network(n)
        ref = single(total)[0]
        print(
            f"tree of {n:3d} vessels ({total} cells): {us:6.1f} us/cell-step, {passes:.2f} Newton passes a step "
            f"(one vessel of {total} cells: {PASSES[0]:.2f}); {us / ref:.2f}x one vessel of {total} cells, "
            f"{us / base16:.2f}x one of 16"
        )
    bifurcation()


if __name__ == "__main__":
    main()
